"""Protocols: YAML condition tables -> validated Protocol -> conditions -> per-participant plan."""

from study.protocol.load import load_protocol
from study.protocol.model import ProtocolSpec, protocol_json_schema
from study.protocol.plan import PLAN_COLUMNS, make_plan, plan_csv
from study.protocol.schedule import Condition, Plan, PlannedTrial
from study.protocol.validated import Protocol

__all__ = [
    "Protocol",
    "load_protocol",
    "ProtocolSpec",
    "protocol_json_schema",
    "PLAN_COLUMNS",
    "make_plan",
    "plan_csv",
    "Condition",
    "Plan",
    "PlannedTrial",
]
