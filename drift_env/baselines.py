"""Baseline policies with stable-baselines3's ``predict`` interface, acting on the env's
observations alone (single (13,) or batched (n, 13)).

- :class:`SlidingModePolicy`: the paper's sliding-mode wheel-torque controller on the
  slip-input LQR, rebuilt for each target found in the observation (and cached). It keeps its
  nominal model whatever the plant is (friction, mass, suspension).
- :class:`EquilibriumTorquePolicy`: the target's equilibrium torques, no feedback: the floor.
"""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from drift_env._core import (
    TARGET_MODELS,
    SlidingModeController,
    TorqueLqrController,
    VehicleParams,
    sliding_mode_torques,
    steady_states,
    torque_lqr_torques,
)
from drift_env.array_policy import ArrayPolicy
from drift_env.envs.config import DriftConfig, params_of
from drift_env.envs.core import OBS_DIM, decode, obs_indices, observation_batch, observation_fields
from drift_env.errors import InvalidArgumentError, NoSteadyStateError, UntrustedFileError
from drift_env.general_path import GeneralPathController
from drift_env.scaling import Similarity
from drift_env.scenarios import SUCCESS_BAND

STATE_ERRORS = ("speed_error", "sideslip_error", "yaw_rate_error", "omega_front_error", "omega_rear_error")
"""Observation entries of (V, beta, r, omega_F, omega_R) minus the target's."""
TARGET = (
    "target_speed",
    "target_sideslip",
    "target_yaw_rate",
    "target_omega_front",
    "target_omega_rear",
    "steering",
    "target_torque_front",
    "target_torque_rear",
)
"""Observation entries that identify the target equilibrium."""
TARGET_COLUMNS = obs_indices(*TARGET)


# How far the observed target may be from the policy's own equilibrium (float32 rounding of the
# observation is far below these): steering in rad, torques in N m.
STEERING_MATCH = 1e-4
TORQUE_MATCH = 1.0


class _PerTargetController:
    """A controller designed anew for each target an observation names (and cached), acting on
    the observation alone: subclasses say how one is designed (``_design``) and how a batch of
    them computes torques (``_batch_torques``)."""

    def __init__(self, params: Any, torque_limit: float, model: str) -> None:
        self.params: VehicleParams = params_of(params)
        self.torque_limit = float(torque_limit)
        if model not in TARGET_MODELS:
            raise InvalidArgumentError(f"model must be one of {TARGET_MODELS}, got {model!r}")
        self.model = model
        self._controllers: dict[bytes, tuple[Any, np.ndarray]] = {}

    def _design(self, eq: Any) -> Any:
        raise NotImplementedError

    @staticmethod
    def _batch_torques(controllers: list[Any], states: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def controller(self, observation: np.ndarray) -> Any:
        """The controller of the target that one observation names (cached per target)."""
        return self._cached(np.asarray(observation[TARGET_COLUMNS], dtype=np.float32).tobytes(), observation)[0]

    def _cached(self, key: bytes, observation: np.ndarray) -> tuple[Any, np.ndarray]:
        """(controller, its equilibrium's state) of the target whose observed entries are ``key``."""
        entry = self._controllers.get(key)
        if entry is None:
            eq = observed_equilibrium(observation, self.params, self.model, type(self).__name__)
            entry = (self._design(eq), np.asarray(eq.state))
            self._controllers[key] = entry
        return entry

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs, single = observation_batch(observation)
        if len(obs) == 0:
            return np.zeros((0, 2), dtype=np.float32), None
        keys = np.ascontiguousarray(obs[:, TARGET_COLUMNS], dtype=np.float32)
        entries = [self._cached(key.tobytes(), row) for key, row in zip(keys, obs, strict=True)]
        states = np.array([eq_state for _, eq_state in entries]) + decode(obs, STATE_ERRORS)
        torques = self._batch_torques([ctrl for ctrl, _ in entries], states)
        actions = np.clip(torques / self.torque_limit, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), None


class SlidingModePolicy(_PerTargetController):
    """The paper's controller as a policy: ``predict(obs) -> (actions, None)``.

    Args:
        params: the controller's nominal vehicle (a ``VehicleParams`` or "paper"/"physical");
            must be the env's ``params`` for the targets to be found.
        torque_limit: the env's torque_limit (N m at |action| = 1).
        q, r, lam: controller settings (see ``SlidingModeController``).
        model: the equations the env's targets are steady states of ("base" or "four_wheel",
            the env's ``config.targets_on``); the controller is designed on them.

    ``SlidingModePolicy.for_env(env)`` builds the one for an env's own car, targets and torque
    limit, with the paper's settings (on the 1/10-scale car they do not hold its drifts:
    docs/vehicles.md).
    """

    def __init__(
        self,
        params: Any = "paper",
        torque_limit: float = 5000.0,
        q=None,
        r=None,
        lam: float = 1000.0,
        model: str = "base",
    ) -> None:
        super().__init__(params, torque_limit, model)
        self.lam = float(lam)
        self._settings = {"q": q, "r": r, "lam": self.lam, "torque_limit": self.torque_limit}

    @classmethod
    def for_env(cls, env: Any) -> SlidingModePolicy:
        """The controller designed for ``env``'s car, targets (their equations) and torque limit:
        ``env`` is a DriftCornering env, wrapped or not, a vector env, a ``DriftVecEnv`` or a
        ``DriftConfig``."""
        config = config_of(env)
        return cls(config.vehicle, config.torque_limit, model=config.targets_on)

    def _design(self, eq: Any) -> SlidingModeController:
        return SlidingModeController(eq, **self._settings)

    _batch_torques = staticmethod(sliding_mode_torques)


def observed_equilibrium(observation: np.ndarray, params: VehicleParams, model: str, policy: str) -> Any:
    """The equilibrium of ``params`` on the ``model`` equations that one observation's target
    names; an ``InvalidArgumentError`` naming ``policy`` if it is not one of that car's."""
    speed, sideslip, yaw_rate, steering, torque_front, torque_rear = decode(
        observation,
        ("target_speed", "target_sideslip", "target_yaw_rate", "steering", "target_torque_front", "target_torque_rear"),
    )
    mismatch = InvalidArgumentError(
        f"the observation's target (V* = {speed:.3f} m/s, beta* = {sideslip:.4f} rad, steering {steering:.4f} rad, "
        f"T* = ({torque_front:.1f}, {torque_rear:.1f}) N m) is not an equilibrium of this policy's car; "
        f"build {policy} with the env's params (or with {policy}.for_env(env))"
    )
    try:
        equilibria = steady_states(speed / yaw_rate, speed, sideslip, params, model=model)
    except NoSteadyStateError:
        raise mismatch from None
    eq = min(equilibria, key=lambda e: abs(e.steering - steering))
    if (
        abs(eq.steering - steering) > STEERING_MATCH
        or abs(eq.torque_front - torque_front) > TORQUE_MATCH
        or abs(eq.torque_rear - torque_rear) > TORQUE_MATCH
    ):
        raise mismatch
    return eq


class TorqueLqrPolicy(_PerTargetController):
    """A torque LQR at the control rate as a policy (``TorqueLqrController``, docs/vehicles.md):
    the full-state feedback of the torque-driven model's linearisation at the observed target,
    discretised for the env's control step. It is the baseline for cars whose wheels are too
    heavy for the paper's wheel-speed loop (the 1/10-scale car).

    Args:
        params, torque_limit, model: as ``SlidingModePolicy``.
        control_hz: the env's control rate (the gain is designed for a torque held 1 / control_hz s).
        success_band: the env's band (V, beta, r); Q weighs each error by one over the square of
            ``band_factor`` bands.
        wheel_speed_scale: rad/s of wheel-speed error weighed like that.
    The torques' weight is one over torque_limit squared. ``band_factor`` 3 and
    ``wheel_speed_scale`` 30 rad/s were chosen on validation starts of the 1/10-scale car
    (docs/vehicles.md). ``TorqueLqrPolicy.for_env(env)`` takes the rest from an env.
    """

    def __init__(
        self,
        params: Any = "paper",
        torque_limit: float = 5000.0,
        control_hz: float = 100.0,
        success_band: Any = SUCCESS_BAND,
        model: str = "base",
        band_factor: float = 3.0,
        wheel_speed_scale: float = 30.0,
    ) -> None:
        super().__init__(params, torque_limit, model)
        band = np.asarray(success_band, dtype=float) * band_factor
        if band.shape != (3,) or not np.all(band > 0) or not (wheel_speed_scale > 0 and control_hz > 0):
            raise InvalidArgumentError(
                "success_band must be 3 positive half-widths, band_factor, wheel_speed_scale and control_hz "
                f"positive, got {success_band!r}, {band_factor!r}, {wheel_speed_scale!r}, {control_hz!r}"
            )
        self._q = [*(1.0 / band**2), 1.0 / wheel_speed_scale**2, 1.0 / wheel_speed_scale**2]
        self._r = [1.0 / self.torque_limit**2] * 2
        self._dt = 1.0 / control_hz

    @classmethod
    def for_env(cls, env: Any) -> TorqueLqrPolicy:
        """The torque LQR for ``env``'s car, targets, torque limit, control rate and band."""
        config = config_of(env)
        return cls(config.vehicle, config.torque_limit, config.control_hz, config.success_band, config.targets_on)

    def _design(self, eq: Any) -> TorqueLqrController:
        return TorqueLqrController(eq, self._q, self._r, self._dt, self.torque_limit)

    _batch_torques = staticmethod(torque_lqr_torques)


class EquilibriumTorquePolicy:
    """Constant equilibrium torques of the observed target, no feedback."""

    def __init__(self, torque_limit: float = 5000.0) -> None:
        self.torque_limit = float(torque_limit)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs, single = observation_batch(observation)
        torques = decode(obs, ("target_torque_front", "target_torque_rear"))
        actions = np.clip(torques / self.torque_limit, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), None


# Counter-clockwise <-> clockwise: the entries that change sign in the mirror image of a drift.
MIRRORED = ("sideslip_error", "yaw_rate_error", "target_sideslip", "target_yaw_rate", "steering")
COURSE_LATERAL_GAIN = 0.2  # rad of steering per m of lateral offset
COURSE_HEADING_GAIN = 1.0  # rad of steering per rad of heading error


class CourseController:
    """The paper's controller scheduled along a course (``DriftCourse-v0``), acting on the
    observation alone: on each leg, the sliding-mode torques of that leg's equilibrium (the
    observation's target; a clockwise leg is mirrored to the counter-clockwise drift the
    controller is designed for, whose torques are the same), and, when the steering is an
    action, the leg's equilibrium steering as feed-forward plus a path feedback of our own:

        delta = delta* - lateral_gain * e - heading_gain * e_psi

    with e the lateral offset (m, left positive) and e_psi the heading error (docs/model.md
    section 10, courses). Steering toward the path's centre when the car is outside it; the
    paper has no path controller. With ``action_mode="torques"`` the env holds each leg's
    delta* and only the torques are returned.

    Args:
        config: the env's settings (``env.config``): the layout of its observation, its car,
            torque limit and steering lock.
        lateral_gain, heading_gain: the feedback gains (rad/m, rad/rad); by default
            ``COURSE_LATERAL_GAIN`` over the car's length factor (``drift_env.scaling``: the same
            steering per wheelbase of offset on a smaller car) and ``COURSE_HEADING_GAIN``.
    """

    def __init__(
        self, config: DriftConfig, lateral_gain: float | None = None, heading_gain: float = COURSE_HEADING_GAIN
    ) -> None:
        if not config.is_course:
            raise InvalidArgumentError("CourseController drives courses: the env's config has no course")
        self.config = config
        self.torques = SlidingModePolicy.for_env(config)
        if lateral_gain is None:
            lateral_gain = COURSE_LATERAL_GAIN / Similarity.of(config.vehicle).length
        self.gains = (float(lateral_gain), float(heading_gain))
        fields = {f.name: f for f in observation_fields(config)}
        self._dim = len(fields)
        self._path = [fields[name].index for name in ("lateral_error", "heading_error")]
        self._path_scale = np.array([fields[name].scale for name in ("lateral_error", "heading_error")])
        rack = config.steering_rack
        self._max_steering = None if rack is None else rack["max_angle"]

    @classmethod
    def for_env(cls, env: Any) -> CourseController | GeneralPathController:
        """The project's best course controller for ``env`` (as ``SlidingModePolicy.for_env``
        takes it): the general-path law (``GeneralPathController``) where it was designed and
        validated, the full-size car steering on the single-track or suspension plant; else this
        scheduled law for ``env``'s course, car, targets (their equations), torque limit and rack
        (docs/courses.md says why)."""
        config = config_of(env)
        if not config.is_course:
            raise InvalidArgumentError("CourseController drives courses: the env's config has no course")
        if uses_general_path(config):
            return GeneralPathController(config)
        return cls(config)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs, single = observation_batch(observation, self._dim)
        target = obs[:, :OBS_DIM].copy()
        clockwise = decode(target, ("target_yaw_rate",))[:, 0] < 0
        target[np.ix_(clockwise, obs_indices(*MIRRORED))] *= -1
        torques, _ = self.torques.predict(target)
        if self._max_steering is None:
            actions = torques
        else:
            lateral, heading = (obs[:, self._path] * self._path_scale).T
            delta = decode(obs, ("steering",))[:, 0] - self.gains[0] * lateral - self.gains[1] * heading
            command = np.clip(delta / self._max_steering, -1.0, 1.0)
            actions = np.concatenate([command[:, None], torques], axis=1).astype(np.float32)
        return (actions[0] if single else actions), None


GENERAL_PATH_PLANTS = ("base", "suspension")
"""The plants the general-path law inverts well (on the four-wheel plant it leaves the
figure-eight, docs/courses.md)."""


def uses_general_path(config: DriftConfig) -> bool:
    """Whether ``CourseController.for_env`` gives the general-path law for ``config``: a course
    with the steering as an action, on a plant of ``GENERAL_PATH_PLANTS``, with the full-size
    car its gains were chosen on."""
    full_size = math.isclose(Similarity.of(config.vehicle).length, 1.0)
    return config.steering_rack is not None and config.model in GENERAL_PATH_PLANTS and full_size


def config_of(env: Any) -> DriftConfig:
    """The ``DriftConfig`` of an env: itself if it is one, else the ``config`` of the env or of
    what it wraps (Gymnasium wrappers, ``DriftVecEnv``)."""
    if isinstance(env, DriftConfig):
        return env
    for candidate in (env, getattr(env, "unwrapped", None)):
        config = getattr(candidate, "config", None)
        if isinstance(config, DriftConfig):
            return config
    raise InvalidArgumentError(
        f"env must be a DriftCornering env (wrapped or not), a vector env, a DriftVecEnv or a DriftConfig, got {env!r}"
    )


def sliding_stiffness(params: VehicleParams, torque_limit: float, lam: float) -> float:
    """I_wR lambda / torque_limit, s/rad: the share of the torque range the sliding-mode
    controller spends per rad/s of rear wheel-speed error (0.36 on the paper's car, 4.45 on the
    1/10-scale car: docs/vehicles.md)."""
    return params.wheel_inertia_rear * lam / torque_limit


# Above this sliding stiffness the paper's wheel-speed loop overshoots within a control step and
# the torque LQR is the car's controller (docs/vehicles.md).
MAX_SLIDING_STIFFNESS = 1.0


def torque_controller(env: Any) -> SlidingModePolicy | TorqueLqrPolicy:
    """The project's torque controller for ``env``'s car: the paper's sliding-mode controller
    (``SlidingModePolicy.for_env``), or the torque LQR at the control rate
    (``TorqueLqrPolicy.for_env``) where the car's wheels are too heavy for the paper's
    wheel-speed loop (sliding stiffness above ``MAX_SLIDING_STIFFNESS``: the 1/10-scale car)."""
    config = config_of(env)
    paper = SlidingModePolicy.for_env(config)
    if sliding_stiffness(config.vehicle, config.torque_limit, paper.lam) > MAX_SLIDING_STIFFNESS:
        return TorqueLqrPolicy.for_env(config)
    return paper


def residual_base(
    config: DriftConfig,
) -> SlidingModePolicy | TorqueLqrPolicy | CourseController | GeneralPathController:
    """The controller a residual policy corrects on the env of ``config``: the project's best
    course controller (``CourseController.for_env``) on a course, else the car's
    ``torque_controller``."""
    if config.is_course:
        return CourseController.for_env(config)
    if config.action_mode != "torques":
        raise InvalidArgumentError(
            "a residual policy off a course corrects the controller's torques: it needs action_mode='torques', "
            f"got {config.action_mode!r}"
        )
    return torque_controller(config)


def residual_action(base: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    """The action of a residual policy: the base policy's plus ``scale`` times the learned
    correction, clipped to the action box (one definition for training and evaluation)."""
    return np.clip(np.asarray(base) + scale * np.asarray(correction), -1.0, 1.0).astype(np.float32)


def checked_residual_scale(scale: Any) -> float:
    if not (isinstance(scale, (int, float)) and not isinstance(scale, bool) and 0 < scale <= 2):
        raise InvalidArgumentError(f"scale must be a number in (0, 2], got {scale!r}")
    return float(scale)


class ResidualPolicy:
    """A learned correction on top of a base policy (residual policy learning):
    ``predict(obs)`` returns ``residual_action(base(obs), correction(obs), scale)``. The residual
    training configs (``training/configs.py``) use ``residual_base``: the sliding-mode
    controller, or on a course the course controller."""

    def __init__(self, base: Any, correction: Any, scale: float) -> None:
        self.base, self.correction, self.scale = base, correction, checked_residual_scale(scale)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        base, _ = self.base.predict(observation, deterministic=True)
        correction, _ = self.correction.predict(observation, deterministic=deterministic)
        return residual_action(base, correction, self.scale), None


POLICY_DIR = Path(__file__).resolve().parent / "policies"
PPO_VARIANTS = ("nominal", "domain_randomised", "small_residual_narrow_reward")
"""The shipped policies of DriftCornering-v0 (one target drift)."""
COURSE_PPO_VARIANTS = ("residual_course",)
"""The shipped policies of DriftCourse-v0."""
TENTH_SCALE_PPO_VARIANTS = ("tenth_scale",)
"""The shipped policies of DriftCorneringTenthScale-v0."""
SHIPPED_VARIANTS = (*PPO_VARIANTS, *COURSE_PPO_VARIANTS, *TENTH_SCALE_PPO_VARIANTS)
"""Every shipped policy (``load_ppo``'s variants; each trained by the config of its name)."""


class PPOPolicy:
    """A trained stable-baselines3 PPO policy with its observation normalisation folded in:
    ``predict`` takes the env's raw observations. It needs PyTorch and unpickles its files
    (``trusted``); the same policy as plain arrays is ``ArrayPolicy``, which needs neither."""

    def __init__(self, model, obs_mean: np.ndarray, obs_var: np.ndarray, clip_obs: float, epsilon: float) -> None:
        self.model = model
        self.obs_mean = np.asarray(obs_mean, dtype=np.float64)
        self.obs_std = np.sqrt(np.asarray(obs_var, dtype=np.float64) + epsilon)
        self.clip_obs = float(clip_obs)

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        return np.clip((observation - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs, single = observation_batch(observation, len(self.obs_mean))  # the observation it was trained on
        actions, _ = self.model.predict(self.normalize(obs), deterministic=deterministic)
        actions = np.clip(actions, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), None

    @classmethod
    def load(cls, model_path: str | Path, vecnormalize_path: str | Path | None, *, trusted: bool = False) -> PPOPolicy:
        """A model saved by ``PPO.save`` and the ``VecNormalize.save`` file of its training
        env (None: the model saw raw observations). Both files unpickle what they hold, which
        can run code: ``trusted=True`` says they come from someone you trust."""
        _refuse_untrusted(trusted, [p for p in (model_path, vecnormalize_path) if p is not None])
        PPO = _stable_baselines3().PPO
        model = PPO.load(str(model_path), device="cpu")
        width = model.observation_space.shape[0]
        if vecnormalize_path is None:
            return cls(model, np.zeros(width), np.ones(width), np.inf, 0.0)
        # VecNormalize.load does the same unpickling, then needs an env to wrap; only the
        # statistics are used here.
        with open(vecnormalize_path, "rb") as f:
            norm = pickle.load(f)
        if not norm.norm_obs:
            return cls(model, np.zeros(width), np.ones(width), np.inf, 0.0)
        return cls(model, norm.obs_rms.mean, norm.obs_rms.var, norm.clip_obs, norm.epsilon)

    @classmethod
    def from_run(cls, run_dir: str | Path, *, trusted: bool = False, raw_observations: bool = False) -> PPOPolicy:
        """The best model of a run folder of ``training.train``, of rl-zoo3
        (``logs/ppo/<env id>_<n>/``) or of any stable-baselines3 run that keeps ``best_model.zip``
        (else its one ``.zip``) and a ``vecnormalize.pkl`` (or ``vec_normalize.pkl``) beside it
        or one folder down; without one, ``raw_observations=True`` says the model saw the env's
        raw observations. ``trusted`` as for ``load``."""
        run_dir = Path(run_dir)
        if not run_dir.is_dir():
            raise FileNotFoundError(f"no run folder at {run_dir}")
        model_path = run_dir / "best_model.zip"
        if not model_path.exists():
            zips = sorted(run_dir.glob("*.zip"))
            if len(zips) != 1:
                raise FileNotFoundError(
                    f"{run_dir} has no best_model.zip and {len(zips)} other .zip files; pass a folder with one model"
                )
            model_path = zips[0]
        norms = [p for name in VECNORMALIZE_FILES for p in (run_dir / name, *run_dir.glob(f"*/{name}")) if p.exists()]
        if len(norms) > 1:
            raise FileNotFoundError(f"{run_dir} has several VecNormalize files {norms}; keep the model's one")
        if not norms and not raw_observations:
            raise FileNotFoundError(
                f"{run_dir} has no {' or '.join(VECNORMALIZE_FILES)}: a model trained on normalised observations "
                "would act on raw ones; pass raw_observations=True if it saw raw observations"
            )
        return cls.load(model_path, norms[0] if norms else None, trusted=trusted)


def _refuse_untrusted(trusted: bool, paths: list[str | Path]) -> None:
    if not trusted:
        names = ", ".join(str(p) for p in paths)
        raise UntrustedFileError(
            f"loading {names} unpickles what the files hold, which can run code; pass trusted=True "
            f"(drift-evaluate: --trusted) if they come from someone you trust, or load the run's "
            f"{POLICY_FILE} (python -m training.export <run folder> writes it), which holds arrays only"
        )


Learned = TypeVar("Learned", ArrayPolicy, PPOPolicy)

POLICY_FILE = "policy.npz"
"""A run folder's best model as plain arrays (``ArrayPolicy``; ``training.export`` writes it)."""


def policy_of_run(
    run_dir: str | Path, *, trusted: bool = False, raw_observations: bool = False
) -> ArrayPolicy | PPOPolicy | ResidualPolicy:
    """What a run folder's best model acts as: its ``policy.npz`` (``ArrayPolicy``: no
    PyTorch, nothing unpickled), else ``PPOPolicy.from_run`` (``trusted`` and
    ``raw_observations`` as there); for a run of a residual config (``residual_scale`` > 0 in
    its config) that correction on the controller of the run's car."""
    run_dir = Path(run_dir)
    if (run_dir / POLICY_FILE).is_file():
        policy = ArrayPolicy.load(run_dir / POLICY_FILE)
        return as_trained(policy, policy.config)
    sb3 = PPOPolicy.from_run(run_dir, trusted=trusted, raw_observations=raw_observations)
    config_path = run_dir / "config.json"
    return as_trained(sb3, json.loads(config_path.read_text()) if config_path.exists() else {})


def as_trained(policy: Learned, config: dict[str, Any]) -> Learned | ResidualPolicy:
    """The policy as its training config (a run's ``config.json`` contents) had it act: alone,
    or as the correction of the controller of the config's car (``residual_scale`` > 0)."""
    scale = config.get("residual_scale", 0.0)
    if not scale:
        return policy
    env = DriftConfig(**config.get("env_kwargs", {}))  # the env's defaults where the run kept them
    return ResidualPolicy(residual_base(env), policy, scale)


VECNORMALIZE_FILES = ("vecnormalize.pkl", "vec_normalize.pkl")


def _stable_baselines3():
    try:
        import stable_baselines3
    except ImportError as missing:
        raise ImportError(
            "an SB3 model zip needs stable-baselines3 (and PyTorch): pip install 'drift-env[train]'"
        ) from missing
    return stable_baselines3


def load_ppo(variant: str = "nominal") -> ArrayPolicy | ResidualPolicy:
    """The PPO policy shipped with drift_env, read from its plain array file (NumPy alone, no
    PyTorch): ``"nominal"`` (trained on the random family), ``"domain_randomised"`` (the same
    with tire friction and mass randomised) or ``"small_residual_narrow_reward"`` (a
    ``ResidualPolicy``: a learned correction of the sliding-mode controller of at most 0.1 per
    action, trained with the narrow reward), all for DriftCornering-v0;
    ``"residual_course"`` for DriftCourse-v0 (a learned correction of ``CourseController.for_env``'s
    controller, the general-path law there, steering and torques, of at most 0.1 per action); or ``"tenth_scale"`` for
    DriftCorneringTenthScale-v0 (a learned correction of the 1/10-scale car's torque LQR of at
    most 0.1 per action, docs/vehicles.md). The SB3 zip beside it
    (``POLICY_DIR / f"ppo_{variant}.zip"``) is the same policy, for fine-tuning."""
    if variant not in SHIPPED_VARIANTS:
        raise InvalidArgumentError(f"variant must be one of {SHIPPED_VARIANTS}, got {variant!r}")
    path = POLICY_DIR / f"ppo_{variant}.npz"
    if not path.exists():
        raise FileNotFoundError(
            f"no shipped policy at {path}; train one with: python -m training.train --config {variant} --ship"
        )
    policy = ArrayPolicy.load(path)
    return as_trained(policy, policy.config)
