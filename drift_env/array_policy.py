"""Trained policies as plain arrays: the actor of a stable-baselines3 PPO ``MlpPolicy``, its
observation normalisation and its training config in one ``.npz`` file, read with NumPy alone
(no PyTorch, nothing unpickled) and evaluated bit for bit alike on every x86-64 CPU.

Bit for bit: every operation here is an IEEE-754 basic operation (+, -, *, /, sqrt) applied
element by element, each rounded once whatever the SIMD width, in an order fixed by the code.
Matrix products are therefore sums over the inputs in index order, not BLAS calls (whose
blocking depends on the CPU), and tanh is computed from those operations, not by the CPU's
vector math library. The forward pass runs in float64; PyTorch ran it in float32 when the
policy trained, so actions agree with it to about 1e-6, not to the last bit.

``training.export`` writes these files from a run's ``best_model.zip`` and ``vecnormalize.pkl``
(``training.train`` does it at the end of every run).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from drift_env.envs.core import observation_batch
from drift_env.errors import InvalidArgumentError

FORMAT_VERSION = 1
ACTIVATIONS = ("tanh", "relu")

_LN2_HI = 6.93147180369123816490e-01  # ln 2 split so that k * _LN2_HI is exact (fdlibm's constants)
_LN2_LO = 1.90821492927058770002e-10
_EXP_TERMS = 14  # Taylor terms of exp on |r| <= ln(2) / 2: the last is below 2**-53 of the sum


def exp_nonpositive(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp(u) for u <= 0 (within 2 ulp), from basic operations alone: u = k ln 2 + r with
    |r| <= ln(2) / 2, a Taylor polynomial of exp(r) in Horner form, and 2**k applied exactly."""
    u = np.maximum(u, -745.0)  # below, exp underflows to 0 anyway
    k = np.rint(u / math.log(2.0))
    r = (u - k * _LN2_HI) - k * _LN2_LO
    p = np.ones_like(r)
    for n in range(_EXP_TERMS, 0, -1):
        p = 1.0 + (r / n) * p
    return np.ldexp(p, k.astype(np.int32))


def tanh(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """tanh from basic operations: -m / (2 + m) with m = exp(-2|x|) - 1, signed. Where
    2|x| <= 0.34, m comes from its own series (u times the sum of u**n / (n + 1)!), so that it
    keeps its relative accuracy where exp(-2|x|) is close to 1; beyond, from ``exp_nonpositive``."""
    a = np.minimum(np.abs(x), 400.0)  # tanh(400) is 1 to the last bit
    u = -2.0 * a
    q = np.ones_like(u)
    for n in range(_EXP_TERMS + 1, 1, -1):
        q = 1.0 + (u / n) * q
    m = np.where(a <= 0.17, u * q, exp_nonpositive(u) - 1.0)
    return np.copysign(-m / (2.0 + m), x)


def affine(x: NDArray[np.float64], weight_t: NDArray[np.float64], bias: NDArray[np.float64]) -> NDArray[np.float64]:
    """x @ weight_t + bias for x of shape (n, inputs), summed over the inputs in index order."""
    out = np.broadcast_to(bias, (x.shape[0], bias.shape[0])).copy()
    for j in range(weight_t.shape[0]):
        out += x[:, j : j + 1] * weight_t[j]
    return out


class ArrayPolicy:
    """A trained MLP policy read from a ``.npz`` file (``load``) with its observation
    normalisation folded in: ``predict`` takes the env's raw observations and returns the
    deterministic action (the Gaussian's mean, clipped to the action space [-1, 1]) as float32.

    ``config`` is the training config the file carries (``training.configs.TrainConfig`` as a
    dict: the env keywords, the residual scale), so the policy acts as it trained."""

    def __init__(
        self,
        hidden: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
        action: tuple[NDArray[np.float64], NDArray[np.float64]],
        obs_mean: NDArray[np.float64],
        obs_var: NDArray[np.float64],
        epsilon: float,
        clip_obs: float,
        activation: str = "tanh",
        config: dict[str, Any] | None = None,
    ) -> None:
        if activation not in ACTIVATIONS:
            raise InvalidArgumentError(f"activation must be one of {ACTIVATIONS}, got {activation!r}")
        self.hidden = [(np.asarray(w, np.float64), np.asarray(b, np.float64)) for w, b in hidden]
        self.action = (np.asarray(action[0], np.float64), np.asarray(action[1], np.float64))
        self.obs_mean = np.asarray(obs_mean, np.float64)
        self.obs_var = np.asarray(obs_var, np.float64)
        self.epsilon = float(epsilon)
        self.clip_obs = float(clip_obs)
        self.activation = activation
        self.config = dict(config or {})
        widths = [self.obs_mean.shape[0]] + [b.shape[0] for _, b in self.hidden]
        for k, (w, b) in enumerate([*self.hidden, self.action]):
            if w.shape != (b.shape[0], widths[k]):
                raise InvalidArgumentError(f"layer {k}: weight shape {w.shape} does not take {widths[k]} inputs")
        self._obs_std = np.sqrt(self.obs_var + self.epsilon)
        self._layers = [(np.ascontiguousarray(w.T), b) for w, b in [*self.hidden, self.action]]

    @property
    def obs_dim(self) -> int:
        return int(self.obs_mean.shape[0])

    @property
    def action_dim(self) -> int:
        return int(self.action[1].shape[0])

    def normalize(self, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.clip((observation - self.obs_mean) / self._obs_std, -self.clip_obs, self.clip_obs)

    def forward(self, observation: NDArray[np.float64]) -> NDArray[np.float64]:
        """The unclipped action means of (n, obs_dim) raw observations."""
        x = self.normalize(observation)
        for w_t, b in self._layers[:-1]:
            z = affine(x, w_t, b)
            x = tanh(z) if self.activation == "tanh" else np.maximum(z, 0.0)
        return affine(x, *self._layers[-1])

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs, single = observation_batch(observation, self.obs_dim)
        actions = np.clip(self.forward(obs), -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), None

    # The file ------------------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        arrays: dict[str, Any] = {
            "format_version": np.array(FORMAT_VERSION),
            "activation": np.array(self.activation),
            "config": np.array(json.dumps(self.config)),
            "obs_mean": self.obs_mean,
            "obs_var": self.obs_var,
            "epsilon": np.array(self.epsilon),
            "clip_obs": np.array(self.clip_obs),
            "action_weight": self.action[0],
            "action_bias": self.action[1],
        }
        for k, (w, b) in enumerate(self.hidden):
            arrays[f"hidden_{k}_weight"], arrays[f"hidden_{k}_bias"] = w, b
        with open(path, "wb") as f:
            np.savez(f, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> ArrayPolicy:
        """Reads a file of ``save`` without unpickling anything (``allow_pickle=False``)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no policy file at {path}")
        with np.load(path, allow_pickle=False) as data:
            version = int(data["format_version"])
            if version != FORMAT_VERSION:
                raise InvalidArgumentError(f"{path}: format_version {version}, this drift_env reads {FORMAT_VERSION}")
            hidden: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
            while f"hidden_{len(hidden)}_weight" in data:
                k = len(hidden)
                hidden.append((data[f"hidden_{k}_weight"], data[f"hidden_{k}_bias"]))
            return cls(
                hidden,
                (data["action_weight"], data["action_bias"]),
                data["obs_mean"],
                data["obs_var"],
                float(data["epsilon"]),
                float(data["clip_obs"]),
                str(data["activation"]),
                json.loads(str(data["config"])),
            )
