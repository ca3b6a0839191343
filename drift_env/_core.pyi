"""Type stubs of the compiled module drift_env._core (Rust, PyO3)."""

from collections.abc import Mapping
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

SLIP_SPEED_FLOOR: float

@final
class VehicleParams:
    """Vehicle parameters (SI units); the physical default has g = 9.81 m/s^2."""

    field_names: list[str]
    mass: float
    yaw_inertia: float
    l_front: float
    l_rear: float
    cg_height: float
    wheel_inertia_front: float
    wheel_inertia_rear: float
    wheel_radius_front: float
    wheel_radius_rear: float
    tire_b: float
    tire_c: float
    tire_d: float
    tire_e: float
    gravity: float
    spring_front: float
    spring_rear: float
    damper_front: float
    damper_rear: float
    pitch_inertia: float
    track_front: float
    track_rear: float
    roll_stiffness_front: float
    rear_tire_b_ratio: float
    rear_tire_c_ratio: float
    rear_tire_d_ratio: float
    def __new__(cls, **overrides: float) -> VehicleParams: ...
    @staticmethod
    def paper(**overrides: float) -> VehicleParams: ...
    @staticmethod
    def physical(**overrides: float) -> VehicleParams: ...
    @staticmethod
    def tenth_scale(**overrides: float) -> VehicleParams: ...
    def replace(self, **overrides: float) -> VehicleParams: ...
    def to_dict(self) -> dict[str, float]: ...
    @staticmethod
    def _from_fields(fields: dict[str, float]) -> VehicleParams: ...

@final
class Equilibrium:
    """One steady drifting state of a triple (R, V, beta)."""

    @property
    def radius(self) -> float: ...
    @property
    def speed(self) -> float: ...
    @property
    def sideslip(self) -> float: ...
    @property
    def yaw_rate(self) -> float: ...
    @property
    def steering(self) -> float: ...
    @property
    def torque_front(self) -> float: ...
    @property
    def torque_rear(self) -> float: ...
    @property
    def slip_front(self) -> float: ...
    @property
    def slip_rear(self) -> float: ...
    @property
    def lateral_slip_front(self) -> float: ...
    @property
    def lateral_slip_rear(self) -> float: ...
    @property
    def front_slip(self) -> float: ...
    @property
    def rear_spin(self) -> float: ...
    @property
    def force_front(self) -> tuple[float, float]: ...
    @property
    def force_rear(self) -> tuple[float, float]: ...
    @property
    def load_front(self) -> float: ...
    @property
    def load_rear(self) -> float: ...
    @property
    def omega_front(self) -> float: ...
    @property
    def omega_rear(self) -> float: ...
    @property
    def eigenvalues(self) -> NDArray[np.complex128]: ...
    @property
    def slip_model_eigenvalues(self) -> NDArray[np.complex128]: ...
    @property
    def drivetrains(self) -> tuple[str, ...]: ...
    @property
    def is_stable(self) -> bool: ...
    @property
    def state(self) -> NDArray[np.float64]: ...
    @property
    def model(self) -> str: ...
    @property
    def params(self) -> VehicleParams: ...

def steady_states(
    radius: float, speed: float, sideslip: float, params: VehicleParams | None = None, model: str = "base"
) -> list[Equilibrium]: ...
def rollout(
    params: VehicleParams,
    steering: float,
    initial_state: ArrayLike,
    torques: ArrayLike,
    dt: float,
    model: str = "base",
) -> NDArray[np.float64]: ...
def rates(
    params: VehicleParams,
    steering: float,
    state: ArrayLike,
    torques: tuple[float, float],
    model: str = "base",
) -> NDArray[np.float64]: ...
def rolling_wheel_speeds(
    params: VehicleParams, steering: float, speed: float, sideslip: float, yaw_rate: float
) -> tuple[float, float]: ...

@final
class SlidingModeController:
    """The paper's sliding-mode wheel-torque controller on the slip-input LQR."""

    def __new__(
        cls,
        equilibrium: Equilibrium,
        params: VehicleParams | None = None,
        q: list[float] | tuple[float, float, float] | None = None,
        r: list[float] | tuple[float, float] | None = None,
        lam: float = 1000.0,
        torque_limit: float = 5000.0,
    ) -> SlidingModeController: ...
    @property
    def gains(self) -> NDArray[np.float64]: ...
    @property
    def a(self) -> NDArray[np.float64]: ...
    @property
    def b(self) -> NDArray[np.float64]: ...
    @property
    def riccati_solution(self) -> NDArray[np.float64]: ...
    @property
    def riccati_residual(self) -> float: ...
    @property
    def q(self) -> tuple[float, float, float]: ...
    @property
    def r(self) -> tuple[float, float]: ...
    @property
    def closed_loop_eigenvalues(self) -> NDArray[np.complex128]: ...
    @property
    def lam(self) -> float: ...
    @property
    def torque_limit(self) -> float: ...
    @property
    def equilibrium(self) -> Equilibrium: ...
    def torques(self, state: ArrayLike) -> NDArray[np.float64]: ...
    def simulate(
        self,
        initial_state: ArrayLike,
        steps: int,
        control_dt: float,
        model: str = "base",
        params: VehicleParams | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

def sliding_mode_torques(controllers: list[SlidingModeController], states: ArrayLike) -> NDArray[np.float64]: ...

OBSERVATION: list[tuple[str, str, str, float]]
STEERING_OBSERVATION: list[tuple[str, str, str, float]]
COURSE_OBSERVATION: list[tuple[str, str, str, float]]
COURSES: list[tuple[str, str, list[tuple[float, float, float, float, float]]]]
REWARD_TERMS: list[tuple[str, str]]
INFO_FIELDS: list[tuple[str, int]]
INFO_WIDTH: int
TERMINATIONS: list[str]
OBS_LIMIT: float
PARALLEL_MIN_BATCH: int
MAX_ENVS: int
MAX_TARGET_POOL: int
PAPER_CASES: list[tuple[str, tuple[float, float, float], list[float], tuple[float, float, float]]]
SUCCESS_BAND: list[float]
OBSERVATION_NOISE_KEYS: list[str]
MODELS: list[str]
TARGET_MODELS: list[str]

def drifting_equilibrium(
    radius: float, speed: float, sideslip: float, params: VehicleParams | None = None, model: str = "base"
) -> Equilibrium: ...

@final
class BatchEnv:
    """N DriftCornering episodes stepped in one call, writing into caller-owned buffers."""

    def __new__(cls, config: Mapping[str, Any], seeds: list[int]) -> BatchEnv: ...
    def __len__(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    def steering(self, index: int) -> float: ...
    def course(
        self, index: int
    ) -> tuple[list[tuple[float, float, float, float, float, float, int]], float, float] | None: ...
    def set_threads(self, allowed: bool) -> None: ...
    def set_lanes(self, allowed: bool) -> None: ...
    def set_pose_method(self, method: str) -> None: ...
    def reset(
        self,
        index: int,
        obs: NDArray[np.float32],
        seed: int | None = None,
        target: Mapping[str, Any] | None = None,
        start: tuple[float, float, float] | None = None,
    ) -> None: ...
    def step(
        self,
        actions: NDArray[np.float32],
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        final_obs: NDArray[np.float32],
        info: NDArray[np.float64],
        autoreset: str,
    ) -> None: ...
    def step_one(
        self, action: NDArray[np.float32], autoreset: str
    ) -> tuple[NDArray[np.float32], float, bool, bool, NDArray[np.float64]]: ...
    def target(
        self, index: int
    ) -> tuple[tuple[float, float, float, float, float], float, tuple[float, float], float]: ...
    def full_state(self, index: int) -> NDArray[np.float64]: ...
    def state(self, index: int) -> NDArray[np.float64]: ...
    def plant_params(self, index: int) -> VehicleParams: ...
    def body_forces(self, index: int) -> tuple[tuple[float, float], tuple[float, float]]: ...
    def bench(self, actions: NDArray[np.float32]) -> float: ...
    def evaluations(self) -> int: ...
    @staticmethod
    def bytes_per_env() -> int: ...
    def snapshot(self) -> list[tuple]: ...
    def restore(self, snapshot: list[tuple]) -> None: ...

@final
class TorqueLqrController:
    """A torque LQR at the control rate on one equilibrium."""

    def __new__(
        cls,
        equilibrium: Equilibrium,
        q: list[float],
        r: list[float],
        dt: float,
        torque_limit: float,
        params: VehicleParams | None = None,
    ) -> TorqueLqrController: ...
    @property
    def gains(self) -> NDArray[np.float64]: ...
    @property
    def closed_loop_radii(self) -> list[float]: ...
    @property
    def torque_limit(self) -> float: ...

def torque_lqr_torques(controllers: list[TorqueLqrController], states: ArrayLike) -> NDArray[np.float64]: ...
def _use_errors(classes: dict[str, type[Exception]]) -> None: ...
