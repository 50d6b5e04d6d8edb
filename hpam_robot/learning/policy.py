"""A trained policy as plain arrays: evaluated in numpy, saved as ``.npz``, loaded without pickle
or torch.

stable-baselines3's ``policy.zip`` stores parts of the model with cloudpickle (the spaces, the
learning-rate schedule) and needs torch to load. The deterministic action of its MLP policies is
a small function of the (normalised) observation: for PPO and A2C (``ActorCriticPolicy``)

    h_0 = obs_n,  h_{i+1} = act(W_i h_i + b_i),  a = clip(W_L h_L + b_L, low, high)

(the Gaussian's mean, clipped to the action box as ``predict`` does; gSDE's mean is the same),
and for SAC the same layers with ReLU, then ``a = low + (tanh(y) + 1) (high - low) / 2``.
:class:`MLPPolicy` holds those arrays and evaluates them; :func:`export_sb3` takes them from a
trained model (and checks its actions against ``model.predict`` on probe observations);
``policy.npz`` beside ``policy.zip`` (and ``policy.vecnormalize.json``,
:mod:`.normalization`) is what an evaluation of a run directory loads (:func:`load_run_policy`).

The numpy forward pass is float64 on float32 inputs; it matches torch's float32 pass to ~1e-6
(the export refuses a mismatch above 1e-4 in any action component).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hpam_core.infra.atomic import atomic_write

from .normalization import ObsNormalization, load_normalization

__all__ = ["ACTIVATIONS", "FORMAT", "MLPPolicy", "export_sb3", "load_policy", "load_run_policy",
           "save_policy_npz"]

FORMAT = "hpam.mlp_policy/1"
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0), "identity": lambda x: x}
OUTPUTS = ("clip", "tanh")
EXPORT_TOLERANCE = 1e-4


@dataclass(frozen=True)
class MLPPolicy:
    """A deterministic MLP policy (see the module docstring).

    weights       tuple of arrays (out_i, in_i), the last one the action layer
    biases        tuple of arrays (out_i,)
    activation    of the hidden layers: "tanh", "relu" or "identity"
    output        "clip" (clip to [low, high]) or "tanh" (squash into [low, high])
    action_low, action_high   the action box, shape (n_actions,)
    normalization the observation normalisation applied first (None: raw observations)
    """

    weights: tuple
    biases: tuple
    activation: str
    output: str
    action_low: NDArray
    action_high: NDArray
    normalization: ObsNormalization | None = None

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got "
                             f"{self.activation!r}")
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {list(OUTPUTS)}, got {self.output!r}")
        ws = tuple(np.array(w, dtype=np.float64) for w in self.weights)
        bs = tuple(np.array(b, dtype=np.float64) for b in self.biases)
        if not ws or len(ws) != len(bs):
            raise ValueError(f"weights and biases must be non-empty and of one length, got "
                             f"{len(ws)} and {len(bs)}")
        for i, (w, b) in enumerate(zip(ws, bs, strict=True)):
            if w.ndim != 2 or b.shape != (w.shape[0],):
                raise ValueError(f"layer {i}: weight (out, in) and bias (out,) expected, got "
                                 f"{w.shape} and {b.shape}")
            if i and w.shape[1] != ws[i - 1].shape[0]:
                raise ValueError(f"layer {i} takes {w.shape[1]} inputs, layer {i - 1} gives "
                                 f"{ws[i - 1].shape[0]}")
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise ValueError(f"layer {i}: non-finite weights")
            w.flags.writeable = b.flags.writeable = False
        lo = np.array(self.action_low, dtype=np.float64).reshape(-1)
        hi = np.array(self.action_high, dtype=np.float64).reshape(-1)
        if lo.shape != (ws[-1].shape[0],) or hi.shape != lo.shape or not np.all(lo <= hi):
            raise ValueError(f"action_low/high must be ({ws[-1].shape[0]},) with low <= high, got "
                             f"{lo.shape} and {hi.shape}")
        if self.normalization is not None and self.normalization.obs_dim != ws[0].shape[1]:
            raise ValueError(f"the normalisation is of {self.normalization.obs_dim} observations, "
                             f"the first layer takes {ws[0].shape[1]}")
        for name, v in (("weights", ws), ("biases", bs), ("action_low", lo), ("action_high", hi)):
            object.__setattr__(self, name, v)

    @property
    def obs_dim(self) -> int:
        return int(self.weights[0].shape[1])

    @property
    def n_actions(self) -> int:
        return int(self.weights[-1].shape[0])

    def __call__(self, obs) -> NDArray:
        """The action(s) for observation(s) of shape (..., obs_dim), float32."""
        o = np.asarray(obs)
        if o.shape[-1:] != (self.obs_dim,):
            raise ValueError(f"obs must have a last axis of {self.obs_dim}, got shape {o.shape}")
        h = (self.normalization.normalize_obs(o) if self.normalization is not None
             else o.astype(np.float32)).astype(np.float64)
        f = ACTIVATIONS[self.activation]
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = f(h @ w.T + b)
        y = h @ self.weights[-1].T + self.biases[-1]
        if self.output == "tanh":
            a = self.action_low + 0.5 * (np.tanh(y) + 1.0) * (self.action_high - self.action_low)
        else:
            a = np.clip(y, self.action_low, self.action_high)
        return a.astype(np.float32)

    def act(self, obs, info=None) -> NDArray:
        """``act(obs, info)``: the signature of the evaluation's policies."""
        return self(obs)


def _compact(a: NDArray) -> NDArray:
    """float32 when that holds every value exactly (torch's weights are float32: half the file,
    nothing lost), else float64."""
    a32 = a.astype(np.float32)
    return a32 if np.array_equal(a32.astype(np.float64), a) else a


def save_policy_npz(path, policy: MLPPolicy) -> Path:
    """Write the layers and the action box as ``.npz`` (atomically; a layer in float32 when that is
    exact, :func:`_compact`; the normalisation goes to its own JSON file, :func:`hpam_robot.learning.normalization.save_normalization`)."""
    arrays = {"format": np.array(FORMAT), "activation": np.array(policy.activation),
              "output": np.array(policy.output), "action_low": policy.action_low,
              "action_high": policy.action_high, "n_layers": np.array(len(policy.weights))}
    for i, (w, b) in enumerate(zip(policy.weights, policy.biases, strict=True)):
        arrays[f"weight_{i}"] = _compact(w)
        arrays[f"bias_{i}"] = _compact(b)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path = Path(path)
    with atomic_write(path) as f:
        f.write(buf.getvalue())
    return path


def load_policy(path, normalization: ObsNormalization | None = None) -> MLPPolicy:
    """An :class:`MLPPolicy` from a file written by :func:`save_policy_npz` (``allow_pickle``
    off: an object array in the file is refused)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no policy file {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except ValueError as e:
        raise ValueError(f"{str(path)!r}: not a plain-array policy file ({e})") from None
    if str(d.get("format", "")) != FORMAT:
        raise ValueError(f"{str(path)!r}: not an {FORMAT!r} file")
    n = int(d["n_layers"])
    return MLPPolicy(weights=tuple(d[f"weight_{i}"] for i in range(n)),
                     biases=tuple(d[f"bias_{i}"] for i in range(n)),
                     activation=str(d["activation"]), output=str(d["output"]),
                     action_low=d["action_low"], action_high=d["action_high"],
                     normalization=normalization)


def load_run_policy(run_dir, stem: str = "policy") -> MLPPolicy:
    """The policy of a run directory: ``<stem>.npz`` with ``<stem>.vecnormalize.json`` (if there),
    neither pickle nor torch."""
    run_dir = Path(run_dir)
    npz = run_dir / f"{stem}.npz"
    if not npz.is_file():
        raise ValueError(f"{str(run_dir)!r} has no {npz.name} (a run from before the plain-array "
                         "export: export it once from its trusted policy.zip with "
                         "hpam_robot.learning.policy.export_sb3)")
    norm_path = run_dir / f"{stem}.vecnormalize.json"
    norm = load_normalization(norm_path) if norm_path.is_file() else None
    return load_policy(npz, norm)


def _linears(seq) -> list:
    from torch import nn

    mods = list(seq)
    lin = [m for m in mods if isinstance(m, nn.Linear)]
    acts = {type(m).__name__ for m in mods if not isinstance(m, nn.Linear)}
    return lin, acts


def export_sb3(model, normalization: ObsNormalization | None = None, *, probe: int = 64,
               seed: int = 0) -> MLPPolicy:
    """The deterministic MLP of a stable-baselines3 PPO/A2C (``MlpPolicy``, flat Box spaces) or
    SAC model as an :class:`MLPPolicy`; its actions are checked against ``model.predict`` on
    ``probe`` random normalised observations (ValueError above ``EXPORT_TOLERANCE``)."""
    import torch

    pol = model.policy
    names = {"Tanh": "tanh", "ReLU": "relu"}
    if hasattr(pol, "mlp_extractor"):  # ActorCriticPolicy (PPO, A2C)
        if pol.squash_output:
            raise ValueError("export_sb3: squashed actor-critic policies are not supported")
        lin, acts = _linears(pol.mlp_extractor.policy_net)
        lin.append(pol.action_net)
        output = "clip"
    elif hasattr(pol, "actor") and hasattr(pol.actor, "mu"):  # SAC
        lin, acts = _linears(pol.actor.latent_pi)
        lin.append(pol.actor.mu)
        output = "tanh"
    else:
        raise ValueError(f"export_sb3: unsupported policy {type(pol).__name__}")
    if len(acts) > 1 or not acts <= set(names):
        raise ValueError(f"export_sb3: hidden activations {sorted(acts)} not supported")
    activation = names[acts.pop()] if acts else "identity"
    with torch.no_grad():
        ws = tuple(m.weight.detach().cpu().double().numpy().copy() for m in lin)
        bs = tuple(m.bias.detach().cpu().double().numpy().copy() for m in lin)
    space = model.action_space
    out = MLPPolicy(weights=ws, biases=bs, activation=activation, output=output,
                    action_low=space.low, action_high=space.high, normalization=normalization)
    # the check: the same actions as SB3 on normalised observations
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((probe, out.obs_dim)).astype(np.float32) * 2.0
    want, _ = model.predict(z, deterministic=True)
    raw = MLPPolicy(ws, bs, activation, output, space.low, space.high, None)
    err = float(np.max(np.abs(raw(z) - want)))
    if not err <= EXPORT_TOLERANCE:
        raise ValueError(f"export_sb3: the numpy policy differs from model.predict by {err:.3g}")
    return out
