"""A course law that inverts the model instead of regulating about one leg's equilibrium, after
Goh, Goel and Gerdes ("Toward automated vehicle control beyond the stability limits: drifting
along a general path", 2020): the velocity vector's rotation rate tracks the path, the yaw
acceleration brings the sideslip to its target, and the single-track model is inverted for
the steering angle and the two wheel speeds, which wheel-speed loops turn into torques.
docs/courses.md gives its equations and every choice of ours."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from drift_env.envs.config import DriftConfig
from drift_env.envs.core import observation_batch, observation_fields
from drift_env.errors import InvalidArgumentError

# When the course joins its legs directly (transition_ramp=0), the controller ramps through a
# direction reversal itself, and these limits keep its transient short; the values were chosen on
# the validation courses (seed 2,000,000 on), as were the gains.
RAMPED = {"max_sideslip_rate": 1.0, "max_rear_spin": 20.0, "ramps_reversals": False}
STEPPED = {"max_sideslip_rate": 2.0, "max_rear_spin": 4.0, "ramps_reversals": True}
BISECTIONS = 40  # rear wheel speed to a few mm/s over [free rolling, max_rear_spin x free rolling]


def magic_formula(slip: NDArray[np.float64], b: float, c: float, d: float, e: float) -> NDArray[np.float64]:
    """mu(s) = D sin(C atan(B s - E (B s - atan(B s)))), docs/model.md section 2."""
    x = b * slip
    return d * np.sin(c * np.arctan(x - e * (x - np.arctan(x))))


class GeneralPathController:
    """Steering and wheel torques for ``DriftCourse-v0`` from the observation alone (the steering
    an action): with e the lateral offset, chi the course angle and kappa the path's curvature,

        e''       = -k_p e - k_d e'                    (the path)
        beta'     = -k_beta (beta - beta*)             (the sideslip, at most max_sideslip_rate)
        r'        = k_r (chi'_wanted - beta'_wanted - r)
        V'        = k_V (V* - V)

    give the body's wanted force and yaw moment; the rear axle's share of the lateral force sets
    the rear wheel speed (a saturated rear tire's force turns with its slip), the front axle takes
    the rest, and the front tire's inverse gives the steering angle and the front wheel speed.
    Wheel-speed loops of gain ``wheel_gain`` (1/s) with the wanted tire forces as feed-forward
    give the torques.

    Args:
        config: the env's settings (``env.config``): a course with the steering as an action.
        path_gains: (k_p 1/s^2, k_d 1/s).
        speed_gain, sideslip_gain, yaw_gain, wheel_gain: k_V, k_beta, k_r, the wheel loops', 1/s.
    """

    def __init__(
        self,
        config: DriftConfig,
        path_gains: tuple[float, float] = (6.0, 5.0),
        speed_gain: float = 6.0,
        sideslip_gain: float = 4.0,
        yaw_gain: float = 10.0,
        wheel_gain: float = 50.0,
    ) -> None:
        if not config.is_course:
            raise InvalidArgumentError("GeneralPathController drives courses: the env's config has no course")
        rack = config.steering_rack
        if rack is None:
            raise InvalidArgumentError(
                f"GeneralPathController steers: it needs action_mode='steering_and_torques', got {config.action_mode!r}"
            )
        gains = {"path_gains[0]": path_gains[0], "path_gains[1]": path_gains[1], "speed_gain": speed_gain}
        gains.update(sideslip_gain=sideslip_gain, yaw_gain=yaw_gain, wheel_gain=wheel_gain)
        for name, value in gains.items():
            if not (math.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"{name} must be a finite number > 0, got {value!r}")
        self.config = config
        self.gains = gains
        self.mode = STEPPED if config.transition_ramp == 0 else RAMPED
        p = config.vehicle
        self._front_tire = (p.tire_b, p.tire_c, p.tire_d, p.tire_e)
        self._rear_tire = (
            p.tire_b * p.rear_tire_b_ratio,
            p.tire_c * p.rear_tire_c_ratio,
            p.tire_d * p.rear_tire_d_ratio,
            p.tire_e,
        )
        # The front tire's rising branch, for its inverse: slip magnitude from the friction used.
        slip = np.linspace(0.0, 1.5, 3001)
        mu = magic_formula(slip, *self._front_tire)
        peak = int(np.argmax(mu)) + 1
        self._front_slip, self._front_mu = slip[:peak], mu[:peak]
        self._fields = {f.name: f for f in observation_fields(config)}
        self._dim = len(self._fields)
        self._max_steering = rack["max_angle"]

    def _read(self, obs: NDArray[np.float64], name: str) -> NDArray[np.float64]:
        field = self._fields[name]
        return obs[:, field.index] * field.scale

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs, single = observation_batch(observation, self._dim)
        actions = self._actions(obs)
        return (actions[0] if single else actions), None

    def _actions(self, obs: NDArray[np.float64]) -> NDArray[np.float32]:
        read, g, p = self._read, self.gains, self.config.vehicle
        a, b, m, iz, h = p.l_front, p.l_rear, p.mass, p.yaw_inertia, p.cg_height
        wheelbase, weight = a + b, p.mass * p.gravity
        # The state from the observation: each entry is its target plus its error.
        v_target, beta_target, r_target = (read(obs, k) for k in ("target_speed", "target_sideslip", "target_yaw_rate"))
        speed = v_target + read(obs, "speed_error")
        beta = beta_target + read(obs, "sideslip_error")
        r = r_target + read(obs, "yaw_rate_error")
        omega_front = read(obs, "target_omega_front") + read(obs, "omega_front_error")
        omega_rear = read(obs, "target_omega_rear") + read(obs, "omega_rear_error")
        steering = read(obs, "steering") + read(obs, "steering_error")
        lateral, heading_error = read(obs, "lateral_error"), read(obs, "heading_error")
        curvature = r_target / v_target  # each arc's equilibrium turns at r* = kappa V*
        if self.mode["ramps_reversals"]:
            # A reversal ahead (the 10 m preview curves the other way): aim at the mean of the
            # target and the previews up to 5 m, which turns the step into a ramp ending at it.
            ahead = [(read(obs, f"preview_curvature_{d}m"), read(obs, f"preview_sideslip_{d}m")) for d in (2, 5)]
            reverses = np.sign(read(obs, "preview_curvature_10m")) != np.sign(curvature)
            mean_curvature = (curvature + sum(k for k, _ in ahead)) / 3.0
            mean_sideslip = (beta_target + sum(s for _, s in ahead)) / 3.0
            curvature = np.where(reverses, mean_curvature, curvature)
            beta_target = np.where(reverses, mean_sideslip, beta_target)
        # The path: the course angle's error, e' = V sin(dchi), and the wanted rotation rate.
        course_error = heading_error + (beta - read(obs, "target_sideslip"))
        accel = g["speed_gain"] * (v_target - speed)
        e_rate = speed * np.sin(course_error)
        along = speed * np.cos(course_error) / (1.0 - curvature * lateral)
        turn = (
            -g["path_gains[0]"] * lateral - g["path_gains[1]"] * e_rate - accel * np.sin(course_error)
        ) / np.maximum(speed * np.cos(course_error), 0.5)
        chi_rate = curvature * along + turn
        limit = self.mode["max_sideslip_rate"]
        beta_rate = np.clip(-g["sideslip_gain"] * (beta - beta_target), -limit, limit)
        yaw_accel = g["yaw_gain"] * (chi_rate - beta_rate - r)
        # The body's wanted force (its velocity turning at chi_rate) and yaw moment.
        force_x = m * (accel * np.cos(beta) - speed * chi_rate * np.sin(beta))
        force_y = m * (accel * np.sin(beta) + speed * chi_rate * np.cos(beta))
        rear_y = (a * force_y - iz * yaw_accel) / wheelbase
        load_front = (b * weight - h * force_x) / wheelbase  # the static load transfer, docs/model.md
        load_rear = weight - load_front
        rim_rear, rear_force = self._rear_wheel(speed, beta, r, rear_y, load_rear)
        front = (force_x - rear_force[0], force_y - rear_force[1])
        delta, rim_front, front_wheel_x = self._front_wheel(speed, beta, r, steering, front, load_front)
        rf, rr = p.wheel_radius_front, p.wheel_radius_rear
        k = g["wheel_gain"]
        torque_front = rf * front_wheel_x + p.wheel_inertia_front * k * (rim_front / rf - omega_front)
        torque_rear = rr * rear_force[0] + p.wheel_inertia_rear * k * (rim_rear / rr - omega_rear)
        limit_t = self.config.torque_limit
        actions = np.stack(
            [
                np.clip(delta / self._max_steering, -1.0, 1.0),
                np.clip(torque_front / limit_t, -1.0, 1.0),
                np.clip(torque_rear / limit_t, -1.0, 1.0),
            ],
            axis=1,
        )
        return actions.astype(np.float32)

    def _rear_wheel(self, speed, beta, r, wanted_y, load):
        """The rear rim speed whose tire force has the wanted lateral part, and that force (x, y):
        past free rolling the rear tire slides, its force turns forward as the wheel spins up and
        its lateral part shrinks, so a bisection finds it (or the nearest end of the range)."""
        vx = np.maximum(speed * np.cos(beta), 0.1)
        vy = speed * np.sin(beta) - self.config.vehicle.l_rear * r

        def force(rim):
            sx, sy = (vx - rim) / rim, vy / rim
            slip = np.maximum(np.hypot(sx, sy), 1e-9)
            scale = magic_formula(slip, *self._rear_tire) * load / slip
            return -sx * scale, -sy * scale

        # Only a lateral force against the slide can be had; asking for the other sign asks for none.
        wanted = np.where(np.sign(wanted_y) == -np.sign(vy), np.abs(wanted_y), 0.0)
        low, high = vx, vx * self.mode["max_rear_spin"]
        for _ in range(BISECTIONS):
            mid = 0.5 * (low + high)
            too_much = np.abs(force(mid)[1]) > wanted
            low, high = np.where(too_much, mid, low), np.where(too_much, high, mid)
        rim = 0.5 * (low + high)
        return rim, force(rim)

    def _front_wheel(self, speed, beta, r, steering, force, load):
        """The steering angle and front rim speed whose tire force is ``force`` (body frame),
        its magnitude capped at the tire's peak, and the force's part along the wheel."""
        vx = speed * np.cos(beta)
        vy = speed * np.sin(beta) + self.config.vehicle.l_front * r
        fx, fy = force
        friction = np.minimum(np.hypot(fx, fy) / np.maximum(load, 1.0), self._front_mu[-1] * 0.999)
        slip = np.interp(friction, self._front_mu, self._front_slip)
        delta = steering
        for _ in range(4):  # the force's direction in the wheel frame depends on delta: iterate
            c, s = np.cos(delta), np.sin(delta)
            wheel_x, wheel_y = fx * c + fy * s, -fx * s + fy * c
            size = np.maximum(np.hypot(wheel_x, wheel_y), 1e-9)
            sx, sy = -wheel_x / size * slip, -wheel_y / size * slip
            delta = np.arctan2(vy, vx) - np.arctan2(sy, 1.0 + sx)
        c, s = np.cos(delta), np.sin(delta)
        rim = (vx * c + vy * s) / (1.0 + sx)
        return delta, rim, fx * c + fy * s
