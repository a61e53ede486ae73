"""Controllers: the sampled controller of a 1-DOF device and the chain of stages of an arm.

Stage configurations, the chain's configuration, the stage contract and the registry are light
(pydantic only); the stages and the chain load Pinocchio and the compiled kernels on first use.
"""

from study.lazy import lazy_exports

__all__ = [
    "ControllerConfig", "ControllerChainConfig", "StageConfigUnion", "chain_structure",
    "Stage", "StageConfig", "StageContext", "StageSpec",
    "BUILTIN_STAGES", "stage_specs", "stage_spec",
    "GravityCompensationConfig", "ModelBasedCompensationConfig", "PDCouplingConfig",
    "DamperCouplingConfig", "SpringDamperCouplingConfig", "PassivityControllerConfig",
    "LowPassConfig",
    "ChainOutput", "ControllerChain", "GravityCompensation", "ModelBasedCompensation",
    "PDCoupling", "DamperCoupling", "SpringDamperCoupling", "PassivityController", "LowPass",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "ControllerConfig": "study.control.sampling",
    "ControllerChainConfig": "study.control.chain_config",
    "StageConfigUnion": "study.control.chain_config",
    "chain_structure": "study.control.chain_config",
    "Stage": "study.control.contract",
    "StageConfig": "study.control.contract",
    "StageContext": "study.control.contract",
    "StageSpec": "study.control.contract",
    "BUILTIN_STAGES": "study.control.registry",
    "stage_specs": "study.control.registry",
    "stage_spec": "study.control.registry",
    **{name: "study.control.stage_configs" for name in (
        "GravityCompensationConfig", "ModelBasedCompensationConfig", "PDCouplingConfig",
        "DamperCouplingConfig", "SpringDamperCouplingConfig", "PassivityControllerConfig",
        "LowPassConfig")},
    "ChainOutput": "study.control.tick",
    "ControllerChain": "study.control.chain",
    "GravityCompensation": "study.control.compensation",
    "ModelBasedCompensation": "study.control.compensation",
    "PDCoupling": "study.control.couplings",
    "DamperCoupling": "study.control.couplings",
    "SpringDamperCoupling": "study.control.couplings",
    "PassivityController": "study.control.passivity",
    "LowPass": "study.control.filters",
})
