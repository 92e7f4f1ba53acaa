"""Closed-loop whole-body tracking controller: one small dense QP per control step.

At each control step (after `mj_step1`, so that the mass matrix, bias forces and contacts are
those of the current state) the tracker

1. forms desired accelerations (the reference's own plus PD feedback, kp = (2 pi f)^2 and
   kd = 2 zeta (2 pi f)) for weighted tasks:
   - posture: every dof in the tangent space, a_des = a_ref + kp (q_ref (-) q) + kd (v_ref - v)
     with (-) = `mj_differentiatePos` (free root and hinges alike);
   - stance contacts: a floor contact of the simulation whose point, carried on its body into
     the reference pose, is on the floor there (within lift_height_m) must not slip: its
     acceleration (plus velocity damping) is zero. Any other touching point may still be
     pushed by the floor (the physics pushes it whatever the plan) but is free to leave;
   - balance (com_weight > 0; off by default, see validation.toml): the centre of mass follows
     the reference's, a_com = a_ref + kp (c_ref - c) + kd (v_ref - v) (com_frequency_hz); the
     body's momentum changes only by the floor's forces (and the assistance),
     m a_com = sum f + w_F + m g, so this task is on the contact forces alone; weighted above
     the posture it lets the joints and the trunk give way to move the body. It cannot choose
     which: the cheapest accelerations are the light limbs' (W = diag(M)), so a centre of mass
     the floor cannot move is also followed by swinging the arms;
   - free feet: a foot with no stance contact (swinging, or touching where the reference has
     left the floor) follows the reference foot's position and orientation in the world, so
     that it lands where the reference puts it whatever the trunk did; when the reference foot
     is down (its lowest point within lift_height_m of the floor) the target is lift_height_m
     lower, so that a foot the simulation holds just above the floor is pressed onto it rather
     than left hovering while the reference stands on it;
2. solves, with `daqp`, for x = [lambda, tau, w] (w only with root assistance), eliminating the
   accelerations through the equations of motion M qacc + b = G lambda + S^T tau + R^T w, i.e.
   qacc = B x + c with B = M^-1 [G, S^T, R^T], c = -M^-1 b:

       minimise   sum_i W_i (qacc_i - a_des_i)^2                 (W = diag(M), root x root_weight)
                + c m sum_k |J_k qacc + Jdot_k v + kv J_k v|^2   (stance contacts do not slip)
                + sum_feet m |W_f (J_f qacc + Jdot_f v - a_f)|^2 (free feet, foot_weight)
                + com_weight / m |sum_k f_k + w_F - m (a_com - g)|^2  (balance)
                + r / m (|E lambda|^2 + |tau|^2) + assist_weight / m (|w_F|^2 + |w_T / h|^2)
       subject to lambda >= 0                                    (unilateral, friction pyramid)
                  tau_lo <= tau <= tau_hi                        (the actuators' limits)

   where b = qfrc_bias - qfrc_passive, M includes dt * damping (the implicit integrators and
   Euler's implicit damping), G = J^T E maps the edge forces of an inner friction pyramid at
   each floor contact of the simulation to joint space, S selects the actuated dofs (the free
   root and unactuated joints get no torque) and R the root (assistance). Every constraint is a
   simple bound (measured: a third of the solve time of the same QP with the dynamics as
   equality constraints over [lambda, qacc, w]);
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

from ..mjcf import subtree_bodies
from .config import RolloutSettings
from .kinematic import kinematic_pass
from .prepared import PreparedModel
from .targets import TaskTargets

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
    edges = frames[:, 0, :, None] + mu * (frames[:, 1, :, None] * np.cos(angle) + frames[:, 2, :, None] * np.sin(angle))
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


@dataclass(frozen=True, eq=False)
class QpTerms:
    """One control step's QP over x = [lambda (nl), tau (na), w (nw)]: minimise
    x^T H x / 2 + f^T x subject to lower <= x <= upper (see the module doc).

    contact_pos (C, 3) world [m], contact_frame (C, 3, 3), friction (C,), contact_body (C,):
    the floor contacts; stance (C,): those planned as not slipping;
    edge_map: (3C, nl) world contact forces [N] from lambda; gen: (nv, nl) their generalised
    forces; minv: (nv, nv) M^-1; c: (nv,) -M^-1 b [unit/s^2]. ok: False for a diverged state
    (then only the contact fields are set).
    """

    ok: bool
    H: np.ndarray | None
    f: np.ndarray | None
    lower: np.ndarray | None
    upper: np.ndarray | None
    contact_pos: np.ndarray
    contact_frame: np.ndarray
    friction: np.ndarray
    contact_body: np.ndarray | None = None
    edge_map: np.ndarray | None = None
    gen: np.ndarray | None = None
    minv: np.ndarray | None = None
    c: np.ndarray | None = None
    stance: np.ndarray | None = None

    @staticmethod
    def failed(pos: np.ndarray, frame: np.ndarray, friction: np.ndarray) -> QpTerms:
        return QpTerms(False, None, None, None, None, pos, frame, friction)


class WholeBodyTracker:
    """QP tracking controller for one model (see module doc). `model` is the copy to step."""

    def __init__(self, prep: PreparedModel, settings: RolloutSettings, friction: float, cone_edges: int):
        model = copy.copy(prep.model)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
        self.model = model
        self.prep = prep
        self.settings = settings
        self.friction = float(friction)
        self.cone_edges = int(cone_edges)
        nv = model.nv
        self.nv = nv
        self.mass = prep.mass_kg
        self.lever = prep.com_height_m
        root = np.zeros(nv, bool)
        if prep.root_dof >= 0:
            root[prep.root_dof : prep.root_dof + 6] = True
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
        self.kp_foot, self.kd_foot = gains(settings.foot_frequency_hz)
        self.kp_com, self.kd_com = gains(settings.com_frequency_hz)
        self._com_reg = 2.0 * settings.com_weight / self.mass
        self._jac_com = np.zeros((3, nv))
        self._gravity = model.opt.gravity.copy()
        self.weight_scale = np.where(root, settings.root_weight, 1.0)
        integrator = int(model.opt.integrator)
        # the implicit integrators, and Euler unless its implicit damping is disabled, integrate
        # joint damping implicitly: the accelerations they take are those of M + dt * damping
        euler_damped = integrator == int(mujoco.mjtIntegrator.mjINT_EULER) and not model.opt.disableflags & int(
            mujoco.mjtDisableBit.mjDSBL_EULERDAMP
        )
        implicit = euler_damped or integrator in (
            int(mujoco.mjtIntegrator.mjINT_IMPLICIT),
            int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
        )
        self.implicit_damping = model.opt.timestep * model.dof_damping if implicit else np.zeros(nv)
        side = np.full(model.nbody, -1)
        side[subtree_bodies(model.body_parentid, prep.feet[0])] = 0
        side[subtree_bodies(model.body_parentid, prep.feet[1])] = 1
        self.body_side = side
        self.feet = (int(prep.feet[0]), int(prep.feet[1]))
        # a foot's orientation error [rad] weighs as a position error of its own size [m]
        self.foot_size = np.array(
            [max(float(model.geom_rbound[model.geom_bodyid == b].max(initial=0.0)), 0.05) for b in self.feet]
        )
        self._M = np.zeros((nv, nv))
        self._eye = np.eye(nv)
        self._err = np.zeros(nv)
        self._jacdot = np.zeros((3, nv))
        self._jac6 = np.zeros((6, nv))
        self._jacdot6 = np.zeros((6, nv))
        self._rotvec = np.zeros(3)
        self._ref_data = mujoco.MjData(model)
        angle = 2.0 * np.pi * np.arange(self.cone_edges) / self.cone_edges
        self._cos, self._sin = np.cos(angle), np.sin(angle)
        self._no_contacts = (np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0, int), np.zeros(0), np.zeros(0, bool))
        self._empty_rows: dict[int, np.ndarray] = {}
        # the dofs the torques (then the assistance) act on, and the constant parts of the QP
        self._sel = np.concatenate([self.act, self.root_dofs if self.assist else np.zeros(0, int)]).astype(int)
        self._sel_grid = np.ix_(self._sel, self._sel)
        self._force_reg = 2.0 * settings.force_weight / self.mass
        var_reg = np.full(self._sel.size, self._force_reg)
        if self.assist:
            var_reg[self.act.size :] = (
                2.0 * settings.assist_weight / self.mass * np.array([1.0, 1.0, 1.0] + [1.0 / self.lever**2] * 3)
            )
        self._var_reg = var_reg
        # 1 / limit per direction (0 where the limit is 0: such dofs are checked apart)
        self._inv_hi = np.divide(1.0, self.tau_hi, out=np.zeros(self.act.size), where=self.tau_hi > 0)
        self._inv_lo = np.divide(-1.0, self.tau_lo, out=np.zeros(self.act.size), where=self.tau_lo < 0)
        self._zero_hi, self._zero_lo = self.tau_hi <= 0, self.tau_lo >= 0
        self._any_zero_limit = bool(self._zero_hi.any() or self._zero_lo.any())
        self._lo = np.concatenate([self.tau_lo, np.full(6 if self.assist else 0, -INF)])
        self._hi = np.concatenate([self.tau_hi, np.full(6 if self.assist else 0, INF)])
        self._tau = np.zeros(nv)
        self._wrench = np.zeros(6)
        self.failures = 0
        self._contact_kv = 2.0 * np.pi * settings.contact_damping_hz

    # -- the QP --------------------------------------------------------------------------
    def desired_acceleration(
        self, data: mujoco.MjData, q_ref: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray
    ) -> np.ndarray:
        err = self._err
        mujoco.mj_differentiatePos(self.model, err, 1.0, data.qpos, q_ref)
        return a_ref + self.kp * err + self.kd * (v_ref - data.qvel)

    def still_targets(self, q_ref: np.ndarray) -> TaskTargets:
        """The task targets of the pose q_ref held still (for callers without a reference clip)."""
        kin = kinematic_pass(self.prep, q_ref[None])
        low = np.array([kin.points[0, self.prep.point_side == side, 2].min() for side in (0, 1)])
        return TaskTargets.still(self.model, q_ref, self.feet, low, self._ref_data)

    def _contacts(self, data: mujoco.MjData, targets: TaskTargets):
        """Floor contacts of the simulation: (pos, frame, body, friction, stance) arrays; stance:
        the contact point, carried on its body into the reference pose, is within lift_height_m
        of the floor there. Whether the result labels a foot planted does not matter: the
        floor's friction holds any touching point, so each one the reference keeps down is
        planned as not slipping; one the reference lifts may still be pushed but not held."""
        n = data.ncon
        if n == 0:
            return self._no_contacts
        con = data.contact
        body = self.model.geom_bodyid[con.geom]
        floor = (body[:, 0] == 0) ^ (body[:, 1] == 0)
        keep = np.flatnonzero(floor & (con.exclude == 0) & (con.efc_address >= 0))
        if keep.size == 0:
            return self._no_contacts
        body = body[keep]
        first_moves = body[:, 0] != 0
        moving = np.where(first_moves, body[:, 0], body[:, 1])
        pos = con.pos[keep]
        frame = con.frame[keep].reshape(-1, 3, 3)
        # contact frames point from geom 1 to geom 2: make the normal push the moving body
        frame[first_moves, :2] *= -1.0
        friction = np.minimum(con.friction[keep, 0], self.friction)
        local = np.einsum("kji,kj->ki", data.xmat[moving].reshape(-1, 3, 3), pos - data.xpos[moving])
        ref_z = targets.body_pos[moving, 2] + np.einsum("kj,kj->k", targets.body_mat[moving, 2], local)
        return pos, frame, moving, friction, ref_z <= self.settings.lift_height_m

    def edges(self, frame: np.ndarray, friction: np.ndarray) -> np.ndarray:
        """(C, 3, n) pyramid edges (as pyramid_edges_batch, with the angles precomputed)."""
        mu = friction[:, None, None]
        edges = frame[:, 0, :, None] + mu * (frame[:, 1, :, None] * self._cos + frame[:, 2, :, None] * self._sin)
        edges /= np.sqrt(1.0 + mu**2)
        return edges

    def _foot_task(self, data: mujoco.MjData, side: int, t: TaskTargets):
        """Rows (6, nv), target (6,) and weights (6,) of a free foot following the reference
        foot in the world: J qacc = a_ref + kp e + kd (v_ref - J v) - Jdot v (position of the
        body origin, then orientation; an orientation error weighs as a position error of the
        foot's own size)."""
        model, body = self.model, self.feet[side]
        jac, jdot = self._jac6, self._jacdot6
        mujoco.mj_jacBody(model, data, jac[:3], jac[3:], body)
        mujoco.mj_jacDot(model, data, jdot[:3], jdot[3:], data.xpos[body], body)
        qvel = data.qvel
        err = np.empty(6)
        err[:3] = t.foot_pos[side] - data.xpos[body]
        if t.foot_low[side] <= self.settings.lift_height_m:
            err[2] -= self.settings.lift_height_m  # the reference stands on it: onto the floor
        mujoco.mju_subQuat(self._rotvec, t.foot_quat[side], data.xquat[body])  # in the foot's frame
        err[3:] = data.xmat[body].reshape(3, 3) @ self._rotvec
        ff = np.concatenate([t.foot_acc[side], t.foot_angacc[side]])
        ref_vel = np.concatenate([t.foot_vel[side], t.foot_angvel[side]])
        target = ff + self.kp_foot * err + self.kd_foot * (ref_vel - jac @ qvel) - jdot @ qvel
        weight = 2.0 * self.settings.foot_weight * self.mass * np.repeat([1.0, self.foot_size[side] ** 2], 3)
        return jac.copy(), target, weight

    def com_force(self, data: mujoco.MjData, t: TaskTargets) -> np.ndarray:
        """(3,) world [N]: the external force (floor and assistance) that gives the centre of
        mass the reference's acceleration plus PD feedback, m (a_ref + kp (c_ref - c) +
        kd (v_ref - v) - g)."""
        com = self.model.body_mass @ data.xipos / self.mass
        mujoco.mj_jacSubtreeCom(self.model, data, self._jac_com, 0)
        vel = self._jac_com @ data.qvel
        acc = t.com_acc + self.kp_com * (t.com_pos - com) + self.kd_com * (t.com_vel - vel)
        return self.mass * (acc - self._gravity)

    def build_qp(
        self,
        data: mujoco.MjData,
        q_ref: np.ndarray,
        v_ref: np.ndarray,
        a_ref: np.ndarray,
        targets: TaskTargets | None = None,
    ) -> QpTerms:
        """The QP at the state of `data` (after mj_step1); `ok` is False for a diverged state.
        targets: the reference's centre of mass and feet (None: those of q_ref held still).

        With B = M^-1 G (G = [G_lambda, S^T, R^T]) and c = -M^-1 b, the cost's Hessian and
        gradient are G^T P G and G^T g with the (nv, nv) P = 2 M^-1 W M^-1 + sum_t K^T W_t K and
        g = 2 M^-1 W (c - a_des) + sum_t K^T W_t (J_t c + Jdot_t v - r_t), K = J_t M^-1 (J_t: the
        task rows: stance contacts, free feet). S^T and R^T select dofs, so their blocks of
        G^T P G are entries of P: only the contact-force columns need products.
        """
        model, nv = self.model, self.nv
        if targets is None:
            targets = self.still_targets(q_ref)
        a_des = self.desired_acceleration(data, q_ref, v_ref, a_ref)
        M = self._M
        full_mass_matrix(model, data, M)
        M.flat[:: nv + 1] += self.implicit_damping
        w_q = np.maximum(M.diagonal(), 1e-9) * self.weight_scale
        chol, info = lapack.dpotrf(M, lower=1)
        pos, frame, bodies, friction, stance = self._contacts(data, targets)
        if info != 0 or not np.all(np.isfinite(data.qvel)):
            return QpTerms.failed(pos, frame, friction)
        minv, _ = lapack.dpotrs(chol, self._eye, lower=1)
        c = minv @ (data.qfrc_passive - data.qfrc_bias)
        if not np.all(np.isfinite(c)):
            return QpTerms.failed(pos, frame, friction)

        nc, ne = pos.shape[0], self.cone_edges
        nl = nc * ne
        qvel = data.qvel
        jac = np.empty((3 * nc, nv))  # stacked contact point Jacobians (world)
        jdv = np.empty(3 * nc)
        for k in range(nc):
            mujoco.mj_jac(model, data, jac[3 * k : 3 * k + 3], None, pos[k], int(bodies[k]))
            mujoco.mj_jacDot(model, data, self._jacdot, None, pos[k], int(bodies[k]))
            jdv[3 * k : 3 * k + 3] = self._jacdot @ qvel
        edges = self.edges(frame, friction)  # (nc, 3, ne)
        blocks = np.zeros((nc, 3, nc, ne))
        blocks[np.arange(nc), :, np.arange(nc), :] = edges
        edge_map = blocks.reshape(3 * nc, nl)  # world forces of all contacts from lambda
        gen = jac.T @ edge_map  # (nv, nl) generalised force of a unit force along each edge

        minv_w = minv * w_q  # M^-1 W (columns scaled)
        P = 2.0 * (minv_w @ minv)
        g = 2.0 * (minv_w @ (c - a_des))
        # task rows on the accelerations: stance contacts do not slip, free feet follow theirs
        held = np.repeat(stance, 3)
        rows, goals = [jac[held]], [(-jdv - self._contact_kv * (jac @ qvel))[held]]
        weights = [np.full(int(held.sum()), 2.0 * self.settings.contact_weight * self.mass)]
        stance_side = self.body_side[bodies[stance]]
        for side in (0, 1):
            if not np.any(stance_side == side):
                a, r, w = self._foot_task(data, side, targets)
                rows.append(a)
                goals.append(r)
                weights.append(w)
        A = np.concatenate(rows)
        if A.shape[0]:
            K = A @ minv
            wk = np.concatenate(weights)
            Kw = K.T * wk
            P += Kw @ K
            g += Kw @ (A @ c - np.concatenate(goals))

        # x = [lambda (nl), tau (na), w (nw)]; sel: the dofs tau and w act on
        sel = self._sel
        nx = nl + sel.size
        H = np.empty((nx, nx))
        f = np.empty(nx)
        p_gen = P @ gen
        H[:nl, :nl] = gen.T @ p_gen
        H[:nl, :nl] += self._force_reg * (edge_map.T @ edge_map)  # |E lambda|^2 per contact
        H[nl:, :nl] = p_gen[sel]
        H[:nl, nl:] = H[nl:, :nl].T
        H[nl:, nl:] = P[self._sel_grid]
        # every variable: the same small weight per N m or N (keeps H definite); assistance more
        H.flat[: nl * (nx + 1) : nx + 1] += self._force_reg
        H.flat[nl * (nx + 1) :: nx + 1] += self._var_reg
        f[:nl] = gen.T @ g
        f[nl:] = g[sel]
        if self._com_reg > 0.0 and (nl or self.assist):  # in flight nothing changes the momentum
            net = np.zeros((3, nx))  # the net external force from x
            net[:, :nl] = edge_map.reshape(nc, 3, nl).sum(axis=0)
            if self.assist:
                net[:, nl + self.act.size : nl + self.act.size + 3] = np.eye(3)
            H += self._com_reg * (net.T @ net)
            f -= self._com_reg * (net.T @ self.com_force(data, targets))
        lower = np.concatenate([np.zeros(nl), self._lo])
        upper = np.concatenate([np.full(nl, INF), self._hi])
        return QpTerms(True, H, f, lower, upper, pos, frame, friction, bodies, edge_map, gen, minv, c, stance)

    def control(
        self,
        data: mujoco.MjData,
        q_ref: np.ndarray,
        v_ref: np.ndarray,
        a_ref: np.ndarray,
        timer: dict | None = None,
        targets: TaskTargets | None = None,
    ) -> TrackerStep:
        """Solve the QP at the state of `data` (after mj_step1) and set data.qfrc_applied."""
        start = time.perf_counter()
        qp = self.build_qp(data, q_ref, v_ref, a_ref, targets)
        if not qp.ok:  # a diverged state: keep the last torques
            return self._failed(data, qp.contact_pos, qp.contact_frame, qp.friction)
        # set whenever ok (see QpTerms)
        assert qp.f is not None and qp.gen is not None and qp.edge_map is not None and qp.minv is not None
        nx = qp.f.size
        built = time.perf_counter()
        x, _, flag, _ = daqp.solve(qp.H, qp.f, self._no_rows(nx), qp.upper, qp.lower, np.zeros(nx, dtype=np.int32))
        solved_at = time.perf_counter()
        if timer is not None:
            timer["build"] = timer.get("build", 0.0) + built - start
            timer["solve"] = timer.get("solve", 0.0) + solved_at - built

        if flag < 1 or not np.all(np.isfinite(x)):
            return self._failed(data, qp.contact_pos, qp.contact_frame, qp.friction)
        nl = qp.gen.shape[1]
        lam = np.maximum(x[:nl], 0.0)
        na = self.act.size
        tau = np.zeros(self.nv)
        tau[self.act] = np.clip(x[nl : nl + na], self.tau_lo, self.tau_hi)
        self._tau = tau
        self._wrench = x[nl + na :].copy() if self.assist else np.zeros(6)
        applied = qp.gen @ lam
        applied[self._sel] += x[nl:]
        forces = (qp.edge_map @ lam).reshape(-1, 3)
        self._apply(data)
        return TrackerStep(
            tau=tau,
            root_wrench=self._wrench,
            contact_pos=qp.contact_pos,
            contact_frame=qp.contact_frame,
            contact_force=forces,
            friction=qp.friction,
            qacc=qp.minv @ applied + qp.c,
            solved=True,
        )

    def _no_rows(self, nx: int) -> np.ndarray:
        rows = self._empty_rows.get(nx)
        if rows is None:
            rows = self._empty_rows[nx] = np.zeros((0, nx))
        return rows

    def _apply(self, data: mujoco.MjData) -> None:
        data.qfrc_applied[:] = self._tau
        if self.root_dofs.size:
            data.qfrc_applied[self.root_dofs] = self._wrench

    def _failed(self, data, pos, frame, friction) -> TrackerStep:
        """The QP could not be solved: the previous torques stay applied (counted in failures)."""
        self.failures += 1
        self._apply(data)
        return TrackerStep(
            tau=self._tau.copy(),
            root_wrench=self._wrench.copy(),
            contact_pos=pos,
            contact_frame=frame,
            contact_force=np.zeros((len(pos), 3)),
            friction=friction,
            qacc=np.zeros(self.nv),
            solved=False,
        )

    def torque_ratio(self, tau: np.ndarray) -> float:
        """Largest |tau| / limit in its direction over the actuated dofs (1 = at the limit; a
        torque on a dof whose limit in that direction is 0 counts as infinitely over)."""
        if not self.act.size:
            return 0.0
        t = tau[self.act]
        if self._any_zero_limit and (np.any(t[self._zero_hi] > 0) or np.any(t[self._zero_lo] < 0)):
            return float("inf")
        return float(max((t * self._inv_hi).max(), (-t * self._inv_lo).max()))
