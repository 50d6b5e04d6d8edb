"""The observation normalisation of a training run, saved and loaded without pickle.

stable-baselines3's ``VecNormalize`` keeps running statistics of the observations (``obs_rms``:
mean, variance, count) and of the discounted returns (``ret_rms``), and ``VecNormalize.save``
writes the whole wrapper with pickle. Loading a pickle runs whatever code it names, so a run
directory downloaded from elsewhere must not be loaded that way. :class:`ObsNormalization` holds
what the policy needs (and what a training needs to go on): both statistics, the clip values,
``gamma``, ``epsilon`` and the two switches, and is written as JSON (``<stem>.vecnormalize.json``
beside the policy's zip; floats written by ``repr``, so every float64 comes back bit for bit).

The normalised observation is SB3's (``VecNormalize.normalize_obs``)::

    clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)    as float32

and :meth:`ObsNormalization.normalize_obs` computes it in numpy, without stable-baselines3.

Legacy run directories hold ``<stem>.vecnormalize.pkl``: :func:`load_normalization` refuses it
unless ``allow_pickle=True`` is passed (for a run directory you made or trust), and
:func:`convert_legacy` turns one into the JSON file once.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hpam_core.infra.atomic import atomic_write

__all__ = ["FORMAT", "JSON_SUFFIX", "PICKLE_SUFFIX", "ObsNormalization", "convert_legacy",
           "load_normalization", "normalization_path", "save_normalization"]

FORMAT = "hpam.vecnormalize/1"
JSON_SUFFIX = ".vecnormalize.json"
PICKLE_SUFFIX = ".vecnormalize.pkl"
_FLOATS = ("obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs", "clip_reward", "gamma",
           "epsilon")
_BOOLS = ("norm_obs", "norm_reward")


def _float(d: dict, key: str, what: str) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ValueError(f"{what}: {key!r} must be a finite number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class ObsNormalization:
    """VecNormalize's statistics and settings (see the module docstring).

    obs_mean, obs_var  running mean and variance of each observation component, shape (d,),
                       float64 (var >= 0)
    obs_count          the number of observations they summarise (SB3 starts it at 1e-4)
    ret_mean, ret_var, ret_count   the same for the discounted return (a scalar)
    clip_obs           normalised observations are clipped to [-clip_obs, clip_obs] (> 0)
    clip_reward        normalised rewards likewise (> 0)
    gamma              discount of the return statistics, in [0, 1]
    epsilon            added to the variances before the square root (> 0)
    norm_obs, norm_reward   whether observations / rewards are normalised
    """

    obs_mean: NDArray
    obs_var: NDArray
    obs_count: float
    ret_mean: float
    ret_var: float
    ret_count: float
    clip_obs: float
    clip_reward: float
    gamma: float
    epsilon: float
    norm_obs: bool = True
    norm_reward: bool = True

    def __post_init__(self) -> None:
        mean = np.array(self.obs_mean, dtype=np.float64)
        var = np.array(self.obs_var, dtype=np.float64)
        if mean.ndim != 1 or var.shape != mean.shape:
            raise ValueError(f"obs_mean and obs_var must be 1-d arrays of one shape, got "
                             f"{mean.shape} and {var.shape}")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)):
            raise ValueError("obs_mean must be finite and obs_var finite and >= 0")
        mean.flags.writeable = False
        var.flags.writeable = False
        object.__setattr__(self, "obs_mean", mean)
        object.__setattr__(self, "obs_var", var)
        for name in _FLOATS:
            object.__setattr__(self, name, _float({name: getattr(self, name)}, name,
                                                  "ObsNormalization"))
        for name, lo in (("obs_count", 0.0), ("ret_count", 0.0), ("ret_var", 0.0)):
            if getattr(self, name) < lo:
                raise ValueError(f"{name} must be >= {lo:g}, got {getattr(self, name)!r}")
        for name in ("clip_obs", "clip_reward", "epsilon"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma!r}")
        for name in _BOOLS:
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
            object.__setattr__(self, name, bool(getattr(self, name)))

    def __eq__(self, other) -> bool:  # arrays compared exactly
        if not isinstance(other, ObsNormalization):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name))
                   for f in fields(self))

    __hash__ = None  # arrays inside: not hashable

    @property
    def obs_dim(self) -> int:
        return int(self.obs_mean.shape[0])

    def normalize_obs(self, obs) -> NDArray:
        """Observation(s) of shape (..., d) normalised as VecNormalize does (float32); returned
        unchanged (as float32) when ``norm_obs`` is False."""
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1:] != (self.obs_dim,):
            raise ValueError(f"obs must have a last axis of {self.obs_dim}, got shape {o.shape}")
        if not self.norm_obs:
            return o.astype(np.float32)
        z = np.clip((o - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon),
                    -self.clip_obs, self.clip_obs)
        return z.astype(np.float32)

    # ---- JSON -----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"format": FORMAT, "obs_rms": {"mean": self.obs_mean.tolist(),
                                              "var": self.obs_var.tolist(),
                                              "count": self.obs_count},
                "ret_rms": {"mean": self.ret_mean, "var": self.ret_var, "count": self.ret_count},
                "clip_obs": self.clip_obs, "clip_reward": self.clip_reward, "gamma": self.gamma,
                "epsilon": self.epsilon, "norm_obs": self.norm_obs,
                "norm_reward": self.norm_reward}

    @classmethod
    def from_dict(cls, d: dict, what: str = "normalisation") -> ObsNormalization:
        """The inverse of :meth:`to_dict`; ValueError naming the field for anything missing or
        malformed."""
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise ValueError(f"{what}: not an {FORMAT!r} file (format {got!r})")
        obs, ret = d.get("obs_rms"), d.get("ret_rms")
        if not isinstance(obs, dict) or not isinstance(ret, dict):
            raise ValueError(f"{what}: 'obs_rms' and 'ret_rms' must be objects")
        for key in ("mean", "var"):
            v = obs.get(key)
            if not isinstance(v, list) or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                raise ValueError(f"{what}: obs_rms.{key} must be a list of numbers")
        for key in _BOOLS:
            if not isinstance(d.get(key), bool):
                raise ValueError(f"{what}: {key!r} must be true or false, got {d.get(key)!r}")
        return cls(obs_mean=np.array(obs["mean"], dtype=np.float64),
                   obs_var=np.array(obs["var"], dtype=np.float64),
                   obs_count=_float(obs, "count", f"{what}: obs_rms"),
                   ret_mean=_float(ret, "mean", f"{what}: ret_rms"),
                   ret_var=_float(ret, "var", f"{what}: ret_rms"),
                   ret_count=_float(ret, "count", f"{what}: ret_rms"),
                   clip_obs=_float(d, "clip_obs", what), clip_reward=_float(d, "clip_reward", what),
                   gamma=_float(d, "gamma", what), epsilon=_float(d, "epsilon", what),
                   norm_obs=d["norm_obs"], norm_reward=d["norm_reward"])

    # ---- stable-baselines3 ----------------------------------------------------------------------
    @classmethod
    def from_vecnormalize(cls, vecnorm) -> ObsNormalization:
        """The statistics of a ``stable_baselines3`` ``VecNormalize`` (flat Box observations)."""
        if isinstance(vecnorm.obs_rms, dict):
            raise ValueError("ObsNormalization: dict observation spaces are not supported")
        o, r = vecnorm.obs_rms, vecnorm.ret_rms
        return cls(obs_mean=np.asarray(o.mean, dtype=np.float64).copy(),
                   obs_var=np.asarray(o.var, dtype=np.float64).copy(), obs_count=float(o.count),
                   ret_mean=float(np.asarray(r.mean)), ret_var=float(np.asarray(r.var)),
                   ret_count=float(r.count), clip_obs=float(vecnorm.clip_obs),
                   clip_reward=float(vecnorm.clip_reward), gamma=float(vecnorm.gamma),
                   epsilon=float(vecnorm.epsilon), norm_obs=bool(vecnorm.norm_obs),
                   norm_reward=bool(vecnorm.norm_reward))

    def apply_to(self, vecnorm) -> None:
        """Set these statistics and settings on a ``VecNormalize`` (to evaluate with it or to go
        on training); its observation size must match."""
        if tuple(np.shape(vecnorm.obs_rms.mean)) != (self.obs_dim,):
            raise ValueError(f"the VecNormalize observes {np.shape(vecnorm.obs_rms.mean)}, these "
                             f"statistics ({self.obs_dim},)")
        vecnorm.obs_rms.mean = self.obs_mean.copy()
        vecnorm.obs_rms.var = self.obs_var.copy()
        vecnorm.obs_rms.count = self.obs_count
        vecnorm.ret_rms.mean = np.float64(self.ret_mean)
        vecnorm.ret_rms.var = np.float64(self.ret_var)
        vecnorm.ret_rms.count = self.ret_count
        vecnorm.clip_obs, vecnorm.clip_reward = self.clip_obs, self.clip_reward
        vecnorm.gamma, vecnorm.epsilon = self.gamma, self.epsilon
        vecnorm.norm_obs, vecnorm.norm_reward = self.norm_obs, self.norm_reward


def normalization_path(directory, stem: str = "policy") -> Path:
    """``<directory>/<stem>.vecnormalize.json``."""
    return Path(directory) / f"{stem}{JSON_SUFFIX}"


def save_normalization(path, norm: ObsNormalization) -> Path:
    """Write ``norm`` as JSON (atomically)."""
    path = Path(path)
    text = json.dumps(norm.to_dict(), indent=1, allow_nan=False) + "\n"
    with atomic_write(path) as f:
        f.write(text.encode())
    return path


def _load_pickle(path: Path) -> ObsNormalization:
    import pickle  # only for a legacy file the caller said to trust

    try:
        import stable_baselines3  # noqa: F401  (the pickle names its classes)
    except ImportError:
        from . import RL_INSTALL_HINT
        raise ImportError(f"reading the legacy pickle {str(path)!r}: {RL_INSTALL_HINT}") from None
    with open(path, "rb") as f:
        vecnorm = pickle.load(f)
    return ObsNormalization.from_vecnormalize(vecnorm)


def load_normalization(path, *, allow_pickle: bool = False) -> ObsNormalization:
    """The statistics from a JSON file written by :func:`save_normalization`.

    ``path`` may also be a run directory (``policy.vecnormalize.json`` in it) or a legacy
    ``.vecnormalize.pkl``: a pickle is refused (ValueError, before the file is opened) unless
    ``allow_pickle=True``, because unpickling runs the code the file names."""
    path = Path(path)
    if path.is_dir():
        json_path = normalization_path(path)
        pkl_path = path / f"policy{PICKLE_SUFFIX}"
        if json_path.is_file() or not pkl_path.is_file():
            path = json_path
        else:
            path = pkl_path
    if path.suffix == ".pkl":
        if not allow_pickle:
            raise ValueError(
                f"{str(path)!r} is a pickle (a legacy VecNormalize file): loading it runs the code "
                "it names. Convert a file you trust once with "
                "hpam_robot.learning.normalization.convert_legacy(path) (or pass "
                "allow_pickle=True); run directories now carry policy.vecnormalize.json")
        return _load_pickle(path)
    if not path.is_file():
        raise ValueError(f"no normalisation file {str(path)!r}")
    try:
        d = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{str(path)!r} is not valid JSON: {e}") from None
    return ObsNormalization.from_dict(d, what=str(path))


def convert_legacy(pkl_path, json_path=None) -> Path:
    """Read a trusted legacy ``<stem>.vecnormalize.pkl`` once (needs stable-baselines3) and write
    ``<stem>.vecnormalize.json`` beside it (or at ``json_path``). The pickle is left in place."""
    pkl_path = Path(pkl_path)
    if not pkl_path.name.endswith(PICKLE_SUFFIX):
        raise ValueError(f"expected a *{PICKLE_SUFFIX} file, got {str(pkl_path)!r}")
    if json_path is None:
        json_path = pkl_path.with_name(pkl_path.name[:-len(PICKLE_SUFFIX)] + JSON_SUFFIX)
    return save_normalization(json_path, load_normalization(pkl_path, allow_pickle=True))
