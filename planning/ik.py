"""Inverse kinematics: damped least squares CLIK with joint-limit clamping, multi-seed.

Used through ``RobotModel.ik``. The error is the body twist ``log6(T_tcp^-1 T_target)``
in the TCP frame and the step solves it with the TCP's LOCAL Jacobian, so a converged
step is a Gauss-Newton step and a good seed converges in a handful of iterations.
"""

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

# Damping: lambda^2 grows with the squared error, so far from the target (and near
# singularities) steps stay short, while near the solution the step is plain Gauss-Newton.
DAMPING_MIN = 1e-6
DAMPING_PER_ERR2 = 1e-2
# Largest joint change in one iteration (rad): keeps a far seed from jumping branches.
MAX_STEP_RAD = 0.5
# Weight of rotation error against position error when ranking failed attempts (m/rad):
# 1 rad of orientation error counts like 0.1 m of position error.
ROT_WEIGHT_M_PER_RAD = 0.1
# A seed whose error has not dropped by STALL_RATIO within STALL_ITERS iterations is
# stuck (local minimum, joint limit, target out of reach): stop it early, so that an
# unreachable target costs a few ms, not n_seeds * max_iter iterations.
STALL_ITERS = 8
STALL_RATIO = 1e-3
_I6 = np.eye(6)
_I6.flags.writeable = False


@dataclass(frozen=True)
class IKResult:
    """Outcome of an IK query.

    ``q`` (rad): the solution, or the attempt that came closest when ``success`` is
    False. ``pos_err_m`` / ``rot_err_rad``: remaining TCP error of ``q``, position in
    the base frame and rotation angle. ``iterations``: summed over all seeds.
    """

    q: np.ndarray
    success: bool
    pos_err_m: float
    rot_err_rad: float
    iterations: int
    seeds_tried: int


@dataclass(frozen=True)
class _Attempt:
    q: np.ndarray
    pos_err: float
    rot_err: float
    iterations: int
    converged: bool


class CLIKSolver:
    """Solves for one frame of one model; owns a Pinocchio data (one per thread)."""

    def __init__(self, model: pin.Model, frame_id: int, q_min: np.ndarray, q_max: np.ndarray):
        self._model, self._fid = model, frame_id
        self._data = model.createData()
        self.q_min, self.q_max = q_min, q_max
        # Joints with >= 2 pi of travel: a solution may be shifted by 2 pi towards the seed.
        self._wraps = (q_max - q_min) >= 2.0 * np.pi - 1e-9
        # Random seeds cover one turn only; more would only repeat poses.
        self._seed_lo = np.where(self._wraps, np.maximum(q_min, -np.pi), q_min)
        self._seed_hi = np.where(self._wraps, np.minimum(q_max, np.pi), q_max)

    def solve(self, T_target: pin.SE3, q_seed: np.ndarray, tool: pin.SE3 | None,
              n_seeds: int, rng: np.random.Generator | int | None, pos_tol: float,
              rot_tol: float, max_iter: int) -> IKResult:
        """Seed first; if it fails, ``n_seeds`` random seeds, keeping the success nearest ``q_seed``.

        ``rng``: a Generator, an int seed, or None for seed 0; made only when a random
        seed is needed (creating a Generator costs ~25 us, a converging solve ~200 us).
        """
        args = (T_target, tool, pos_tol, rot_tol, max_iter)
        best = self._run(np.minimum(np.maximum(q_seed, self.q_min), self.q_max), *args)
        total, tried = best.iterations, 1
        # A converged seed is kept: it lies on the seed's branch, where callers want to stay.
        if not best.converged and n_seeds > 0:
            if not isinstance(rng, np.random.Generator):
                rng = np.random.default_rng(0 if rng is None else rng)
            for _ in range(n_seeds):
                a = self._run(rng.uniform(self._seed_lo, self._seed_hi), *args)
                a = _Attempt(self.wrap_towards(a.q, q_seed), a.pos_err, a.rot_err,
                             a.iterations, a.converged)
                total, tried = total + a.iterations, tried + 1
                best = self._better(best, a, q_seed)
        return IKResult(best.q, best.converged, best.pos_err, best.rot_err, total, tried)

    def _better(self, a: _Attempt, b: _Attempt, q_seed: np.ndarray) -> _Attempt:
        if a.converged != b.converged:
            return a if a.converged else b
        if a.converged:
            da, db = np.linalg.norm(a.q - q_seed), np.linalg.norm(b.q - q_seed)
            return a if da <= db else b
        cost = lambda t: t.pos_err + ROT_WEIGHT_M_PER_RAD * t.rot_err  # noqa: E731
        return a if cost(a) <= cost(b) else b

    def _run(self, q: np.ndarray, T_target: pin.SE3, tool: pin.SE3 | None, pos_tol: float,
             rot_tol: float, max_iter: int) -> _Attempt:
        model, data, fid = self._model, self._data, self._fid
        q_min, q_max = self.q_min, self.q_max
        tool_inv_action = None if tool is None else tool.inverse().action
        p_target = T_target.translation
        best = (np.inf, q, np.inf, np.inf)  # (cost, q, pos_err, rot_err) of the best visited q
        since_best = 0
        for it in range(max_iter + 1):
            pin.computeJointJacobians(model, data, q)  # also runs forward kinematics
            T = pin.updateFramePlacement(model, data, fid)
            if tool is not None:
                T = T * tool
            twist = pin.log6(T.actInv(T_target)).vector  # body twist TCP -> target, [v, w]
            dp = p_target - T.translation
            pos_err, w = math.sqrt(dp @ dp), twist[3:]
            rot_err = math.sqrt(w @ w)
            cost = pos_err + ROT_WEIGHT_M_PER_RAD * rot_err
            if cost < best[0] * (1.0 - STALL_RATIO):
                best, since_best = (cost, q, pos_err, rot_err), 0
            else:
                since_best += 1
            if (pos_err < pos_tol and rot_err < rot_tol) or it == max_iter:
                break
            if since_best >= STALL_ITERS:
                break  # a local minimum, a limit, or out of reach: let another seed try
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
            if tool_inv_action is not None:
                J = tool_inv_action @ J  # flange body Jacobian -> TCP body Jacobian
            lam2 = DAMPING_MIN + DAMPING_PER_ERR2 * float(twist @ twist)
            # (J J^T + lam2 I) is symmetric positive definite: a Cholesky solve (dposv)
            # costs ~2 us where np.linalg.solve costs ~13 us on a 6x6.
            _, x, info = lapack.dposv(J @ J.T + lam2 * _I6, twist)
            if info != 0:
                break  # not positive definite: only NaN in J can do that; give up this seed
            dq = J.T @ x
            peak = np.abs(dq).max()
            if peak > MAX_STEP_RAD:
                dq *= MAX_STEP_RAD / peak
            q = np.minimum(np.maximum(q + dq, q_min), q_max)
        converged = pos_err < pos_tol and rot_err < rot_tol
        if converged:
            return _Attempt(q, pos_err, rot_err, it, True)
        return _Attempt(best[1], best[2], best[3], it, False)

    def wrap_towards(self, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Shift wide-range joints by multiples of 2 pi towards ``q_ref``, staying in limits."""
        k = np.round((q_ref - q) / (2.0 * np.pi))
        shifted = q + 2.0 * np.pi * k
        ok = self._wraps & (shifted >= self.q_min) & (shifted <= self.q_max)
        return np.where(ok, shifted, q)
