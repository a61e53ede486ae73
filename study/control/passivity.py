"""The time-domain passivity observer/controller.

Passivity. :class:`PassivityController` is the time-domain passivity observer/controller of
Hannaford and Ryu (2002) in impedance causality, by default on the port between the virtual
environment and the device (004, Fig. 6: "alpha ... is applied to virtual power between the
simulation and the HI"): the model-based compensation is deliberately active (it cancels
physical friction) and is not on that port. A sampled coupling also generates energy inside the
virtual environment, which the light object carries and the device's port hardly sees;
``observe: coupling`` puts the observer on the coupling's two-port instead (exact work of the
held forces at both ends, the springs' stored energy known) and its damping inside the coupling.
See the class for both variants.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.control.batching import BatchedStage, as_batch, same_structure, trial_rows
from study.control.contract import StageContext
from study.control.tick import Tick
from study.kernels import kernel

__all__ = ["PassivityController"]

class PassivityController(BatchedStage):
    """Time-domain passivity observer and controller (Hannaford and Ryu 2002).

    Sign convention. ``f`` is the force the port applies to the handle and ``v`` the port
    velocity; the power flowing into the virtual environment is ``-f . v``. A passive environment
    keeps the observed energy ``E >= 0``.

    Ports (``observe``).

    * ``device``: the one-port between the virtual environment and the device, ``v = v_h`` the
      handle velocity. The observer holds ``E(n) = T sum_k -f(k) . v(k)`` over the forces actually
      delivered (after any later stage and saturation, see :meth:`commit`); they include the
      controller's own damping, so the energy it dissipated is in ``E``. This pairs the force of
      a tick with the velocity measured at its start, as Hannaford and Ryu do. When the chain
      has a virtual object, the observer starts with the energy the couplings' springs hold at
      its first sample, ``1/2 K |x_o - x_h|^2``: the ``E_0`` of 004's Eq. 1, the energy stored
      in the environment at the start, which a coupling that holds the object's weight gives
      back when the object is set down (without it the observer would take that return for
      generated energy and damp the set-down).
    * ``coupling``: the two-port of the virtual coupling, handle on one side and virtual object
      on the other, ``v = v_h - v_o``. A sampled coupling generates energy inside the virtual
      environment, between its two ends: its spring force is held over the tick that follows
      the sample, so over one tick it takes in ``K r(k) (r(k+1) - r(k)) = 1/2 K (r(k+1)^2 -
      r(k)^2) - 1/2 K (r(k+1) - r(k))^2`` (``r`` its stretch) and gives back ``1/2 K dr^2`` more
      than a spring (Colgate's ``K T / 2``). A device-side observer cannot see that energy when
      the light object carries it (the handle hardly moves), and the pairing ``f(k) v(k)``,
      with ``v(k)`` the backward difference, books ``+1/2 K dr^2`` instead: it hides exactly the
      generated energy. This observer books, at each tick, the exact work the forces held over
      the previous tick did on both ends, ``-(f_h . dx_h + f_o . dx_o)``, from the measured
      displacements (encoder angles for the handle, the simulation for the object) and the
      forces delivered (the handle's after any later stage and saturation, see :meth:`hold`).
      Its damping ``-alpha (v_h - v_o)`` acts on the handle and, opposite, on the object: a
      damper inside the coupling. The observer starts with the energy the coupling's springs
      hold at its first sample, ``1/2 K |x_o - x_h|^2`` (``K`` the couplings' total stiffness):
      a coupling that starts stretched (holding the object's weight) may give it back.
      Encoder quantisation biases this observer: each count the handle moves books about
      ``1/2 K q^2`` (``q`` one count at the handle) as generated, because the force changes one
      tick after the count does (about 10 mJ over a transfer of the friction task with the
      mass-normalised 10 Hz coupling and the Virtuose's 55 um counts), and the controller, which
      knows the springs' storage (below), acts on it: on 004's chain (that coupling, a 100 Hz
      low-pass after the controller) it adds up to 12 N during 1.5 s of a 1.8 s transfer. A
      ``window_s`` or ``forgetting_time_s`` memory does not remove it (they forget stored energy,
      not deficits). Use this port where the coupling is not passive by design (stiff, lightly
      damped), the device's port for a coupling that is.

    Controller (impedance causality). Each tick, with the environment's force ``f_ve(n)``, the
    port would hold ``W = E + T (-f_ve . v)`` (the energy of the tick to come, predicted from
    the velocities). If ``W < 0`` the controller adds the damping
    ``alpha = min(-W / (T max(|v|^2, v_floor^2)), max_damping)`` and the port renders
    ``f = f_ve - alpha v``, which brings ``W`` back to zero unless the floor or the cap bind; what
    remains is carried to the next tick. In ``per_axis`` mode each world axis has its own
    observer and damping (``v_i`` and ``f_i``), a stricter condition than the port's. On the
    coupling's port the storage function is known (the couplings' springs, ``1/2 K |r|^2``), and
    the controller keeps the energy the coupling dissipated, not merely the energy it took in,
    from going negative: ``W = E - 1/2 K |r - T v|^2 + T (-f_ve . v)``, the energy taken in less
    what the springs will hold after the tick (``r`` changes at ``-v``). For a spring ``K`` and
    damper ``B`` this is ``W = D + T (B - K T / 2) |v|^2`` with ``D`` the dissipated energy so
    far: the controller supplies the damping Colgate's bound asks for, tick by tick, as soon as
    the coupling's own falls short (with ``E >= 0`` alone it would wait until the generated
    energy exceeded what the springs store, then act in bursts).

    Memory. Energy stored by a passive element (a damped coupling absorbs energy all the time)
    hides later activity until it is spent. ``window_s`` observes only the last ``window_s``
    seconds (a running sum over a ring buffer); ``forgetting_time_s`` lets a positive ``E`` decay
    with that time constant (a deficit is never forgotten).

    Parameters
    ----------
    configs : PassivityControllerConfig or sequence of them
        Stage parameters, one per trial of the batch (the same ``observe``, ``mode`` and
        ``window_s``).
    period_s : float
        Controller period T, s.
    coupling_stiffness : float or sequence of float
        Total stiffness (per trial, or one for all) of the couplings the ``coupling`` observer
        watches, N/m (for the energy they hold at the start).

    Attributes
    ----------
    observes_coupling : bool
        Whether the observer is on the coupling's two-port (``observe: coupling``).
    """

    @classmethod
    def build(cls, configs: Any, context: StageContext) -> PassivityController:
        """The stage of a chain (:class:`~study.control.contract.StageSpec`): it observes the
        couplings built before it, and the chain's output reports its energy and damping."""
        stage = cls(configs, context.period_s, context.coupling_stiffness.copy())
        context.tick.passivity_energy = stage.energy_total
        context.tick.passivity_alpha = stage.alpha_largest
        return stage

    def __init__(self, configs: Any, period_s: float, coupling_stiffness: Any = 0.0) -> None:
        configs, self._single = as_batch(configs)
        same_structure(configs)
        config = self.config = configs[0]
        trials = len(configs)
        self._stiffness = np.broadcast_to(np.asarray(coupling_stiffness, float), trials).copy()
        self._period = float(period_s)
        self._per_axis = config.mode == "per_axis"
        self._enabled = np.array([c.enabled for c in configs], dtype=bool)
        self._any_enabled = bool(self._enabled.any())
        self.observes_coupling = config.observe == "coupling"
        self._k = k = 3 if self._per_axis else 1
        self._floor2 = np.array([c.velocity_floor for c in configs], dtype=float) ** 2
        self._cap = np.array([c.max_damping for c in configs], dtype=float)
        tau = np.array([math.inf if c.forgetting_time_s is None else c.forgetting_time_s
                        for c in configs])
        # (the kernels read an empty array as "none")
        self._forget = np.exp(-period_s / tau) if np.isfinite(tau).any() else np.zeros(0)
        window = max(1, round(config.window_s / period_s)) if config.window_s is not None else 0
        self._ring = np.zeros((window, trials, k))
        self._e = np.zeros((trials, k))
        self._w = np.zeros((trials, k))  # the energy after the coming tick, before correction
        self._alpha = np.zeros((trials, k))
        self._storage = np.zeros((trials, k))  # coupling port: the springs' energy after the tick
        self._head = 0
        # one value per trial: the energy held (summed over the axes) and the largest damping
        self.energy_total = np.zeros(trials) if self._per_axis else self._e[:, 0]
        """Observed energy of each trial after the last tick, J (summed over the axes)."""
        self.alpha_largest = np.zeros(trials) if self._per_axis else self._alpha[:, 0]
        """Damping added to each trial by the last correction, N s/m (its largest axis)."""
        # coupling port: forces held over the last tick and the positions at its start
        self._held = np.zeros((4, trials, 3))
        self._no_velocity = np.zeros((trials, 3))  # the port velocity's other end, device port
        self._holding = False
        self._started = False

    @property
    def energy(self) -> np.ndarray:
        """Observed energy E, J: one value for the port, or one per world axis."""
        return self._view(self._e).copy()

    @property
    def alpha(self) -> np.ndarray:
        """Damping added by the last correction, N s/m (one value, or one per world axis)."""
        return self._view(self._alpha).copy()

    def reset(self) -> None:
        """Empty the observer."""
        self._e.fill(0.0)
        self._alpha.fill(0.0)
        self._storage.fill(0.0)
        self._ring.fill(0.0)
        self._head = 0
        self._holding = False
        self._started = False

    def _correct(self, f: np.ndarray, v_h: np.ndarray, v_o: np.ndarray, f_out: np.ndarray,
                 force_passivity: np.ndarray) -> bool:
        """Set ``alpha`` for the port force ``f`` (port velocity ``v = v_h - v_o``) and, when a
        trial needs it, add the correction ``-alpha v`` to ``f_out`` and write it into
        ``force_passivity``; False when no trial needs one (``alpha`` is then zero)."""
        return _passivity_correct(f, v_h, v_o, self._e, self._storage, self._ring, self._head,
                                  self._period, self._per_axis, self._enabled, self._floor2,
                                  self._cap, self._w, self._alpha, f_out, force_passivity)

    def control(self, force: Any, velocity: Any) -> np.ndarray:
        """Force to render at the port this tick (the observer is not updated: see
        :meth:`commit` and :meth:`hold`).

        Parameters
        ----------
        force : array_like
            Force of the virtual environment on the handle, N (3 values, or N x 3).
        velocity : array_like
            Port velocity, m/s (3 values, or N x 3): ``v_h``, or ``v_h - v_o`` on the coupling's
            port.

        Returns
        -------
        numpy.ndarray
            ``force - alpha v``, N.
        """
        trials = self._e.shape[0]
        f = trial_rows(force, trials)
        out = f.copy()
        if self._any_enabled:
            self._correct(f, trial_rows(velocity, trials), self._no_velocity, out,
                          np.zeros((trials, 3)))
        return self._view(out)

    def commit(self, force: Any, velocity: Any) -> None:
        """Book the energy ``-T f . v`` of the force actually delivered this tick (device port).

        Parameters
        ----------
        force : array_like
            Port force on the handle as delivered (after later stages and saturation), N.
        velocity : array_like
            Handle velocity of the tick, m/s.
        """
        trials = self._e.shape[0]
        self._commit(trial_rows(force, trials), trial_rows(velocity, trials))

    def _commit(self, f: np.ndarray, v: np.ndarray) -> None:
        self._head = _passivity_commit(f, v, self._period, self._per_axis, self._e, self._ring,
                                       self._head, self._forget)

    def hold(self, force_handle: Any, force_object: Any, handle_position: Any,
             object_position: Any) -> None:
        """Remember the coupling forces delivered this tick and where both ends are at its start
        (coupling port); :meth:`observe` books their work at the next tick.

        Parameters
        ----------
        force_handle, force_object : array_like
            Forces delivered to the handle (after later stages and saturation) and to the
            object, N, world axes.
        handle_position, object_position : array_like
            Measured positions of the handle and of the object's grasp point, m.
        """
        trials = self._e.shape[0]
        _passivity_hold(self._held, *(trial_rows(a, trials) for a in (
            force_handle, force_object, handle_position, object_position)))
        self._holding = True

    def observe(self, handle_position: Any, object_position: Any) -> None:
        """Book the work the forces of the last :meth:`hold` did over the displacements since
        (coupling port): ``-(f_h . (x_h - x_h0) + f_o . (x_o - x_o0))``, J. The first call
        after a reset books the energy the couplings' springs hold."""
        trials = self._e.shape[0]
        self._observe(trial_rows(handle_position, trials), trial_rows(object_position, trials))

    def _observe(self, x_h: np.ndarray, x_o: np.ndarray) -> None:
        self._head = _passivity_observe(x_h, x_o, self._held, self._stiffness, not self._started,
                                        self._holding, self._per_axis, self._e, self._ring,
                                        self._head, self._forget)
        self._started = True
        self._holding = False

    def apply(self, w: Tick) -> None:
        """Book the last tick's work (coupling port) and add the controller's damping force to
        the port force."""
        if self.observes_coupling:
            if not w.has_object:
                raise ValueError("passivity_controller with observe: coupling needs the virtual "
                                 "object's state")
            self._observe(w.x_h, w.x_o)
            v_o = w.v_o
            _passivity_storage(w.x_h, w.x_o, w.v_h, v_o, self._period, self._stiffness,
                               self._per_axis, self._storage)
        else:
            if not self._started and w.has_object:  # E_0: what the couplings' springs hold
                self._head = _passivity_observe(w.x_h, w.x_o, self._held, self._stiffness, True,
                                                False, self._per_axis, self._e, self._ring,
                                                self._head, self._forget)
            self._started = True
            v_o = self._no_velocity
        # (a chain has one passivity controller: force_passivity, zero at the tick's start, is
        # its own)
        if self._any_enabled:
            self._correct(w.f, w.v_h, v_o, w.f, w.force_passivity)

    def deliver(self, w: Tick) -> None:
        """Book (device port) or hold (coupling port) the forces delivered this tick."""
        if self.observes_coupling:
            self.hold(w.f, w.force_object, w.x_h, w.x_o)
        else:
            self._commit(w.f, w.v_h)
        if self._per_axis:  # (on the port, the totals are views of the observer's arrays)
            _passivity_totals(self._e, self._alpha, self.energy_total, self.alpha_largest)


@kernel
def _passivity_book(e, i, j, sample, ring, head, forget):
    """Add one tick's energy ``sample`` to observer ``e[i, j]``, through the window (``ring``,
    its slot ``head``) or the forgetting (``forget``, per trial); empty arrays: neither."""
    if ring.shape[0]:
        e[i, j] -= ring[head, i, j]
        ring[head, i, j] = sample
    e[i, j] += sample
    if forget.shape[0] and e[i, j] > 0.0:
        e[i, j] *= forget[i]


@kernel
def _passivity_commit(f, v, period, per_axis, e, ring, head, forget):
    """Book ``-T f . v`` (per axis: ``-T f_i v_i``) of the delivered force; returns the window's
    next slot."""
    for i in range(f.shape[0]):
        if per_axis:
            for j in range(3):
                _passivity_book(e, i, j, f[i, j] * v[i, j] * -period, ring, head, forget)
        else:
            power = f[i, 0] * v[i, 0] + f[i, 1] * v[i, 1] + f[i, 2] * v[i, 2]
            _passivity_book(e, i, 0, -period * power, ring, head, forget)
    return (head + 1) % ring.shape[0] if ring.shape[0] else 0


@kernel
def _passivity_observe(x_h, x_o, held, stiffness, start, holding, per_axis, e, ring, head,
                       forget):
    """Coupling port: at the ``start``, book the energy the couplings' springs hold,
    ``1/2 K |x_o - x_h|^2``; if ``holding``, book the work of the forces held over the last
    tick, ``-(f_h . (x_h - x_h0) + f_o . (x_o - x_o0))``. Returns the window's next slot."""
    slots = ring.shape[0]
    if start:
        for i in range(x_h.shape[0]):
            total = 0.0
            for j in range(3):
                r = x_o[i, j] - x_h[i, j]
                value = 0.5 * stiffness[i] * (r * r)
                if per_axis:
                    _passivity_book(e, i, j, value, ring, head, forget)
                else:
                    total += value
            if not per_axis:
                _passivity_book(e, i, 0, total, ring, head, forget)
        head = (head + 1) % slots if slots else 0
    if holding:
        for i in range(x_h.shape[0]):
            total = 0.0
            for j in range(3):
                work = (held[0, i, j] * (x_h[i, j] - held[2, i, j])
                        + held[1, i, j] * (x_o[i, j] - held[3, i, j]))
                if per_axis:
                    _passivity_book(e, i, j, -work, ring, head, forget)
                else:
                    total += work
            if not per_axis:
                _passivity_book(e, i, 0, -total, ring, head, forget)
        head = (head + 1) % slots if slots else 0
    return head


@kernel
def _passivity_storage(x_h, x_o, v_h, v_o, period, stiffness, per_axis, storage):
    """Energy the couplings' springs will hold after the coming tick, ``1/2 K |r - T v|^2``
    with ``r = x_o - x_h`` and ``v = v_h - v_o``, J (per axis, or summed)."""
    for i in range(x_h.shape[0]):
        total = 0.0
        for j in range(3):
            r = x_o[i, j] - x_h[i, j] - period * (v_h[i, j] - v_o[i, j])
            if per_axis:
                storage[i, j] = r * r * (0.5 * stiffness[i])
            else:
                total += r * r
        if not per_axis:
            storage[i, 0] = total * (0.5 * stiffness[i])


@kernel
def _passivity_correct(f, v_h, v_o, e, storage, ring, head, period, per_axis, enabled, floor2,
                       cap, w, alpha, f_out, force_passivity):
    """The controller's damping for the tick (:class:`PassivityController`): the energy ``w``
    the port would hold after it, ``E - storage - T f . v`` (less the window's oldest slot), and
    where it is negative in an enabled trial ``alpha = min(-w / (T max(|v|^2, v_floor^2)),
    cap)``; the damping force ``-alpha v`` is added to ``f_out`` and written into
    ``force_passivity``. Returns whether any trial needed it (else ``alpha`` is zero and the
    outputs untouched)."""
    trials, k = w.shape
    short = False
    for i in range(trials):
        for j in range(k):
            if per_axis:
                power = f[i, j] * (v_h[i, j] - v_o[i, j])
            else:
                power = 0.0
                for r in range(3):
                    power += f[i, r] * (v_h[i, r] - v_o[i, r])
            value = e[i, j] - storage[i, j]
            value -= period * power
            if ring.shape[0]:
                value -= ring[head, i, j]
            w[i, j] = value
            short = short or (value < 0.0 and enabled[i])
    if not short:
        alpha[...] = 0.0
        return False
    for i in range(trials):
        for j in range(k):
            if per_axis:
                v = v_h[i, j] - v_o[i, j]
                v2 = v * v
            else:
                v2 = 0.0
                for r in range(3):
                    v = v_h[i, r] - v_o[i, r]
                    v2 += v * v
            a = np.minimum(-w[i, j] / (period * np.maximum(v2, floor2[i])), cap[i])
            alpha[i, j] = a if w[i, j] < 0.0 and enabled[i] else 0.0
        for r in range(3):
            damping = -(alpha[i, r if per_axis else 0] * (v_h[i, r] - v_o[i, r]))
            f_out[i, r] += damping
            force_passivity[i, r] = damping
    return True


@kernel
def _passivity_hold(held, force_handle, force_object, handle_position, object_position):
    """Coupling port: remember the tick's delivered forces and where both ends are."""
    for i in range(force_handle.shape[0]):
        for j in range(3):
            held[0, i, j] = force_handle[i, j]
            held[1, i, j] = force_object[i, j]
            held[2, i, j] = handle_position[i, j]
            held[3, i, j] = object_position[i, j]


@kernel
def _passivity_totals(e, alpha, energy_total, alpha_largest):
    """Per-axis observers' energy summed over the axes and their largest damping, per trial."""
    for i in range(e.shape[0]):
        energy_total[i] = e[i, 0] + e[i, 1] + e[i, 2]
        alpha_largest[i] = np.maximum(np.maximum(alpha[i, 0], alpha[i, 1]), alpha[i, 2])


