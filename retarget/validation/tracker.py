"""Closed-loop whole-body tracking controller: one small dense QP per control step.

At each control step (after `mj_step1`, so that the mass matrix, bias forces and contacts are
those of the current state) the tracker

1. forms desired generalised accelerations in the tangent space:
   a_des = a_ref + kp * (q_ref (-) q) + kd * (v_ref - v), with (-) = `mj_differentiatePos`
   (free root and hinges alike), kp = (2 pi f)^2 and kd = 2 zeta (2 pi f) per dof family;
2. solves, with `daqp`, for x = [lambda, tau, w] (w only with root assistance), eliminating the
   accelerations through the equations of motion M qacc + b = G lambda + S^T tau + R^T w, i.e.
   qacc = B x + c with B = M^-1 [G, S^T, R^T], c = -M^-1 b:

       minimise   sum_i W_i (qacc_i - a_des_i)^2                 (W = diag(M), root x root_weight)
                + c m sum_k |J_k qacc + Jdot_k v + kv J_k v|^2   (planted-foot contacts do not slip)
                + r / m (|E lambda|^2 + |tau|^2) + assist_weight / m (|w_F|^2 + |w_T / h|^2)
       subject to lambda >= 0                                    (unilateral, friction pyramid)
                  tau_lo <= tau <= tau_hi                        (the actuators' limits)

   where b = qfrc_bias - qfrc_passive, M includes dt * damping (implicit integrators), G = J^T E
   maps the edge forces of an inner friction pyramid at each floor contact of the simulation to
   joint space, S selects the actuated dofs (the free root and unactuated joints get no torque)
   and R the root (assistance). Every constraint is a simple bound (measured: a third of the
   solve time of the same QP with the dynamics as equality constraints over [lambda, qacc, w]);
3. applies tau (and w) as `qfrc_applied` on a copy of the model with actuation disabled.

Why qfrc_applied instead of actuator controls: the QP already enforces each actuator's own
torque range (forcerange, or the gear-scaled ctrlrange of a motor, see `actuator_limits`), and
the torque it chose is then applied exactly, in the state it was computed for. Converting it
into a position servo's target (ctrl = q + (tau / gear + kv qd) / kp) would be clipped by the
servo's ctrlrange (often the joint range), so a servo near its joint limit could not deliver
torques within its forcerange; motors would be exact either way.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import daqp
import mujoco
import numpy as np
from scipy.linalg import lapack

from .config import RolloutSettings
from .feet import subtree_bodies
from .prepared import PreparedModel

INF = 1e30  # daqp's "no bound"


def full_mass_matrix(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray) -> None:
    """Dense M into `out` (nv, nv): mj_fullM's signature changed in MuJoCo 4 (it takes data)."""
    if hasattr(data, "qM"):
        mujoco.mj_fullM(model, out, data.qM)
    else:
        mujoco.mj_fullM(model, data, out)


def pyramid_edges_batch(frames: np.ndarray, friction: np.ndarray, n: int) -> np.ndarray:
    """(C, 3, n) unit edges of inner friction pyramids (their edges lie on the friction cone, so
    every non-negative combination is inside it); frames: (C, 3, 3) rows normal, t1, t2;
    friction: (C,) coefficients."""
    angle = 2.0 * np.pi * np.arange(n) / n
    mu = np.asarray(friction, float)[:, None, None]
    edges = (frames[:, 0, :, None]
             + mu * (frames[:, 1, :, None] * np.cos(angle) + frames[:, 2, :, None] * np.sin(angle)))
    return edges / np.sqrt(1.0 + mu**2)


@dataclass(frozen=True, eq=False)
class TrackerStep:
    """What one control step decided (also what the tests inspect).

    tau: (nv,) applied joint-space force [N m or N], zero on the root and unactuated dofs.
    root_wrench: (6,) assistance on the root dofs (force world [N], torque local [N m]).
    contact_pos: (C, 3) world [m]; contact_frame: (C, 3, 3) rows normal, tangent 1, tangent 2;
    contact_force: (C, 3) world force the QP plans at each floor contact [N]; friction: (C,).
    qacc: (nv,) planned accelerations (zeros when the QP failed); solved: False when the QP
    failed (the previous torques stay applied).
    """

    tau: np.ndarray
    root_wrench: np.ndarray
    contact_pos: np.ndarray
    contact_frame: np.ndarray
    contact_force: np.ndarray
    friction: np.ndarray
    qacc: np.ndarray
    solved: bool


class WholeBodyTracker:
    """QP tracking controller for one model (see module doc). `model` is the copy to step."""

    def __init__(self, prep: PreparedModel, settings: RolloutSettings, friction: float, cone_edges: int):
        model = copy.copy(prep.model)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        self.model = model
        self.settings = settings
        self.friction = float(friction)
        self.cone_edges = int(cone_edges)
        nv = model.nv
        self.nv = nv
        self.mass = prep.mass_kg
        self.lever = prep.com_height_m
        root = np.zeros(nv, bool)
        if prep.root_dof >= 0:
            root[prep.root_dof:prep.root_dof + 6] = True
        self.root_dofs = np.flatnonzero(root)
        self.act = np.flatnonzero(prep.actuated & ~root)
        self.tau_lo = np.maximum(np.nan_to_num(prep.torque_lo[self.act], neginf=-INF), -INF)
        self.tau_hi = np.minimum(np.nan_to_num(prep.torque_hi[self.act], posinf=INF), INF)
        self.assist = bool(settings.assist) and self.root_dofs.size == 6

        def gains(hz: float) -> tuple[float, float]:
            omega = 2.0 * np.pi * hz
            return omega**2, 2.0 * settings.damping_ratio * omega

        kp_j, kd_j = gains(settings.joint_frequency_hz)
        kp_r, kd_r = gains(settings.root_frequency_hz)
        self.kp = np.where(root, kp_r, kp_j)
        self.kd = np.where(root, kd_r, kd_j)
        self.weight_scale = np.where(root, settings.root_weight, 1.0)
        integrator = int(model.opt.integrator)
        implicit = integrator in (int(mujoco.mjtIntegrator.mjINT_IMPLICIT),
                                  int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST))
        self.implicit_damping = model.opt.timestep * model.dof_damping if implicit else np.zeros(nv)
        side = np.full(model.nbody, -1)
        side[subtree_bodies(model, prep.feet[0])] = 0
        side[subtree_bodies(model, prep.feet[1])] = 1
        self.body_side = side
        self._M = np.zeros((nv, nv))
        self._jac = np.zeros((3, nv))
        self._jacdot = np.zeros((3, nv))
        self._tau = np.zeros(nv)
        self._wrench = np.zeros(6)
        self.failures = 0
        self._contact_kv = 2.0 * np.pi * settings.contact_damping_hz

    # -- the QP --------------------------------------------------------------------------
    def desired_acceleration(self, data: mujoco.MjData, q_ref: np.ndarray, v_ref: np.ndarray,
                             a_ref: np.ndarray) -> np.ndarray:
        err = np.empty(self.nv)
        mujoco.mj_differentiatePos(self.model, err, 1.0, data.qpos, q_ref)
        return a_ref + self.kp * err + self.kd * (v_ref - data.qvel)

    def _contacts(self, data: mujoco.MjData, planted: np.ndarray):
        """Floor contacts of the simulation: (pos, frame, body, friction, rigid) arrays."""
        n = data.ncon
        if n == 0:
            return np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0, int), np.zeros(0), np.zeros(0, bool)
        con = data.contact
        geom = np.asarray(con.geom[:n])
        body = self.model.geom_bodyid[geom]
        floor = (body[:, 0] == 0) ^ (body[:, 1] == 0)
        keep = np.flatnonzero(floor & (np.asarray(con.exclude[:n]) == 0) & (np.asarray(con.efc_address[:n]) >= 0))
        moving = np.where(body[keep, 0] == 0, body[keep, 1], body[keep, 0])
        frame = np.asarray(con.frame[:n])[keep].reshape(-1, 3, 3).copy()
        # contact frames point from geom 1 to geom 2: make the normal push the moving body
        flip = body[keep, 0] != 0
        frame[flip, 0] *= -1.0
        frame[flip, 1] *= -1.0
        friction = np.minimum(np.asarray(con.friction[:n])[keep, 0], self.friction)
        side = self.body_side[moving]
        rigid = (side >= 0) & planted[np.maximum(side, 0)]
        return np.asarray(con.pos[:n])[keep], frame, moving, friction, rigid

    def control(self, data: mujoco.MjData, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray,
                planted: np.ndarray, timer: dict | None = None) -> TrackerStep:
        """Solve the QP at the state of `data` (after mj_step1) and set data.qfrc_applied."""
        start = time.perf_counter()
        model, nv = self.model, self.nv
        a_des = self.desired_acceleration(data, q_ref, v_ref, a_ref)
        full_mass_matrix(model, data, self._M)
        M = self._M
        M[np.diag_indices(nv)] += self.implicit_damping
        bias = data.qfrc_bias - data.qfrc_passive
        pos, frame, bodies, friction, rigid = self._contacts(data, planted)
        nc, ne = pos.shape[0], self.cone_edges
        nl = nc * ne
        nw = 6 if self.assist else 0
        edges = pyramid_edges_batch(frame, friction, ne)  # (nc, 3, ne)
        gen = np.empty((nv, nl))  # generalised force of a unit force along each edge
        jac_rows, jac_target = [], []
        qvel = data.qvel
        jac = self._jac
        for k in range(nc):
            mujoco.mj_jac(model, data, jac, None, pos[k], int(bodies[k]))
            gen[:, k * ne:(k + 1) * ne] = jac.T @ edges[k]
            if rigid[k]:
                mujoco.mj_jacDot(model, data, self._jacdot, None, pos[k], int(bodies[k]))
                jac_rows.append(jac.copy())
                jac_target.append(-(self._jacdot @ qvel) - self._contact_kv * (jac @ qvel))

        # variables x = [lambda (nl), tau (na), w (nw)]; the equations of motion give
        # qacc = B x + c with B = M^-1 [G, S^T, R^T] and c = -M^-1 bias (G: edge forces in
        # joint space, S: torque selection, R: root selection), so that every constraint left
        # is a simple bound (lambda >= 0, tau_lo <= tau <= tau_hi, w free)
        act, na = self.act, self.act.size
        nx = nl + na + nw
        gen_all = np.zeros((nv, nx))
        gen_all[:, :nl] = gen
        gen_all[act, nl + np.arange(na)] = 1.0
        if nw:
            gen_all[self.root_dofs, nl + na + np.arange(6)] = 1.0
        rhs = np.empty((nv, nx + 1))
        rhs[:, :nx] = gen_all
        rhs[:, nx] = -bias
        chol, info = lapack.dpotrf(M, lower=1)
        if info != 0 or not np.all(np.isfinite(rhs)):  # a diverged state: keep the last torques
            return self._failed(data, pos, frame, friction)
        sol, _ = lapack.dpotrs(chol, rhs, lower=1)
        B, c = sol[:, :nx], sol[:, nx]
        w_q = np.maximum(np.diag(M), 1e-9) * self.weight_scale
        Bw = B * w_q[:, None]
        H = 2.0 * (B.T @ Bw)
        f = 2.0 * Bw.T @ (c - a_des)
        if jac_rows:
            jc = np.vstack(jac_rows)
            rc = np.concatenate(jac_target)
            wc = 2.0 * self.settings.contact_weight * self.mass
            jb = jc @ B
            H += wc * jb.T @ jb
            f += wc * jb.T @ (jc @ c - rc)
        if nl:
            # regularise the contact forces themselves, |E lambda|^2 per contact
            gram = np.einsum("kdi,kdj->kij", edges, edges)
            reg = 2.0 * self.settings.force_weight / self.mass
            for k in range(nc):
                sl = slice(k * ne, (k + 1) * ne)
                H[sl, sl] += reg * gram[k]
        # torques: the same small weight per N m as the contact forces per N (keeps H definite)
        diag = np.full(nx, 2.0 * self.settings.force_weight / self.mass)
        if nw:
            scale = np.array([1.0, 1.0, 1.0] + [1.0 / self.lever**2] * 3)
            diag[nl + na:] = 2.0 * self.settings.assist_weight / self.mass * scale
        H[np.diag_indices(nx)] += diag
        lower = np.concatenate([np.zeros(nl), self.tau_lo, np.full(nw, -INF)])
        upper = np.concatenate([np.full(nl, INF), self.tau_hi, np.full(nw, INF)])
        built = time.perf_counter()
        x, _, flag, _ = daqp.solve(H, f, np.zeros((0, nx)), upper, lower, np.zeros(nx, dtype=np.int32))
        solved_at = time.perf_counter()
        if timer is not None:
            timer["build"] = timer.get("build", 0.0) + built - start
            timer["solve"] = timer.get("solve", 0.0) + solved_at - built

        if flag < 1 or not np.all(np.isfinite(x)):
            return self._failed(data, pos, frame, friction)
        lam = np.maximum(x[:nl], 0.0)
        tau = np.zeros(nv)
        tau[act] = np.clip(x[nl:nl + na], self.tau_lo, self.tau_hi)
        self._tau = tau
        self._wrench = x[nl + na:].copy() if nw else np.zeros(6)
        forces = np.einsum("kdi,ki->kd", edges, lam.reshape(nc, ne)) if nc else np.zeros((0, 3))
        self._apply(data)
        return TrackerStep(tau=self._tau.copy(), root_wrench=self._wrench.copy(), contact_pos=pos,
                           contact_frame=frame, contact_force=forces, friction=friction, qacc=B @ x + c,
                           solved=True)

    def _apply(self, data: mujoco.MjData) -> None:
        data.qfrc_applied[:] = self._tau
        if self.root_dofs.size:
            data.qfrc_applied[self.root_dofs] = self._wrench

    def _failed(self, data, pos, frame, friction) -> TrackerStep:
        """The QP could not be solved: the previous torques stay applied (counted in failures)."""
        self.failures += 1
        self._apply(data)
        return TrackerStep(tau=self._tau.copy(), root_wrench=self._wrench.copy(), contact_pos=pos,
                           contact_frame=frame, contact_force=np.zeros((len(pos), 3)), friction=friction,
                           qacc=np.zeros(self.nv), solved=False)

    def torque_ratio(self, tau: np.ndarray) -> float:
        """Largest |tau| / limit in its direction over the actuated dofs (1 = at the limit)."""
        t = tau[self.act]
        limit = np.where(t >= 0, self.tau_hi, -self.tau_lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(limit > 0, np.abs(t) / limit, np.where(t != 0, np.inf, 0.0))
        return float(ratio.max()) if ratio.size else 0.0
