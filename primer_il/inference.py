"""The student as it flies: a read-only inference copy of a :class:`StudentPolicy`.

Two things make a replan cheap at batch 1 (one drone due, the common case):

- **int8 MLP** (``precision="int8"``, the default): the four 1024-wide layers are dynamically
  quantized (int8 weights, per-tensor scales, float activations). At batch 1 the MLP is a chain of
  matrix-vector products bound by reading 13 MB of float32 weights; int8 weights are 4x smaller
  and fit the core's cache. The outputs move by a few 1e-2 at most (within [-1, 1]). The
  activations' int8 scale is chosen per forward, so a drone's candidates also depend slightly on
  the other drones in its batch. ``precision="fp32"`` keeps the trained weights exactly.
- **Compiled slot LSTMs for a single observation**: the LSTM is run over the filled slots only
  (the feature is its output at the last filled slot, as in :class:`SlotEncoder`) by a small
  Numba loop, which beats one ``torch.nn.LSTM`` call's fixed overhead at these sizes. Several
  observations go through the policy's own batched encoders.

With ``mirror`` the network also answers each observation reflected y -> -y (an exact symmetry of
the problem, :mod:`primer_il.augment`), and those K candidates, reflected back, follow the K
direct ones: ``2K`` candidates from one forward over twice the batch. The MLP's cost at batch 2 is
close to its cost at batch 1 (it is bound by reading its weights), and the selection gets a second,
differently erring estimate of each expert answer to choose from.
"""

from __future__ import annotations

import copy
import warnings
from typing import Literal

import numpy as np
import torch
from numba import njit
from torch import nn

from primer_env.observation import OBS_KEYS
from primer_il.augment import mirrored_observation, reflected_actions
from primer_il.policy import SlotEncoder, StudentPolicy, batch_observations

Precision = Literal["fp32", "int8"]
PRECISIONS: tuple[str, ...] = ("fp32", "int8")


def quantized(mlp: nn.Module) -> nn.Module:
    """A copy of ``mlp`` (left unchanged) with every ``nn.Linear`` dynamically quantized to int8."""
    with warnings.catch_warnings():  # the eager API is marked deprecated but is what runs on CPU
        warnings.simplefilter("ignore")
        from torch.ao.quantization import quantize_dynamic

        return quantize_dynamic(mlp, {nn.Linear}, dtype=torch.qint8, inplace=False).eval()


class _SlotLSTM:
    """One-layer LSTM (PyTorch's gate order i, f, g, o) over one unbatched sequence of slots."""

    def __init__(self, encoder: SlotEncoder) -> None:
        lstm = encoder.lstm
        self.w_ih = lstm.weight_ih_l0.detach().numpy().T.copy()  # (in, 4h)
        self.w_hh = lstm.weight_hh_l0.detach().numpy().T.copy()  # (h, 4h)
        self.bias = (lstm.bias_ih_l0 + lstm.bias_hh_l0).detach().numpy().copy()

    def __call__(self, seq: np.ndarray) -> np.ndarray:
        """The last hidden state ``(h,)`` after ``seq (n, in)``; zeros when ``n == 0``."""
        return _lstm_last_hidden(np.ascontiguousarray(seq, dtype=np.float32), self.w_ih, self.w_hh, self.bias)


@njit(cache=True)
def _lstm_last_hidden(seq, w_ih, w_hh, bias):  # pragma: no cover - compiled
    # Compiled loops rather than BLAS calls: BLAS results can depend on the operands' memory
    # alignment in the last bits, which would make a resumed training run fly other paths.
    hidden = w_hh.shape[0]
    h = np.zeros(hidden, dtype=np.float32)
    c = np.zeros(hidden, dtype=np.float32)
    z = np.empty(4 * hidden, dtype=np.float32)
    for t in range(seq.shape[0]):
        z[:] = bias
        for i in range(seq.shape[1]):
            z += seq[t, i] * w_ih[i]
        for i in range(hidden):
            z += h[i] * w_hh[i]
        for j in range(hidden):
            gate_i = 1.0 / (1.0 + np.exp(-z[j]))
            gate_f = 1.0 / (1.0 + np.exp(-z[hidden + j]))
            gate_o = 1.0 / (1.0 + np.exp(-z[3 * hidden + j]))
            c[j] = gate_f * c[j] + gate_i * np.tanh(z[2 * hidden + j])
            h[j] = gate_o * np.tanh(c[j])
    return h


class InferencePolicy:
    """Observations (env dicts) to candidates ``(n, K, 22)`` in [-1, 1], float64, or
    ``(n, 2K, 22)`` with ``mirror`` (see the module docstring).

    Args:
        policy: the trained student; it is copied, so later training does not change this one.
        precision: ``"int8"`` (quantized MLP, the default) or ``"fp32"``.
        mirror: also propose the reflected observation's candidates, reflected back.
    """

    def __init__(self, policy: StudentPolicy, precision: Precision = "int8", mirror: bool = False) -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        if not isinstance(mirror, bool):
            raise ValueError(f"mirror must be true or false, got {mirror!r}")
        self.precision = precision
        self.mirror = mirror
        self.policy = copy.deepcopy(policy).eval()
        self.num_candidates = policy.config.num_candidates
        if precision == "int8":
            self.policy.mlp = quantized(self.policy.mlp)
        p = self.policy
        self._own_mean, self._own_std = p.own_mean.numpy(), p.own_std.numpy()
        self._slot_mean, self._slot_std = p.slot_mean.numpy(), p.slot_std.numpy()
        self._obstacles, self._agents = _SlotLSTM(p.obstacles), _SlotLSTM(p.agents)

    @torch.inference_mode()
    def __call__(self, observations: list[dict]) -> np.ndarray:
        n = len(observations)
        if n == 1:  # one drone (and its reflection): the compiled LSTMs
            features = torch.from_numpy(self._features(observations[0]))
            out = torch.tanh(self.policy.mlp(features)).view(len(features), self.num_candidates, -1)
        else:
            if self.mirror:
                observations = [*observations, *(mirrored_observation(o) for o in observations)]
            out = self.policy(batch_observations(observations))
        out = np.clip(out.double().numpy(), -1.0, 1.0)
        if not self.mirror:
            return out
        return np.concatenate([out[:n], reflected_actions(out[n:])], axis=1)

    def _features(self, obs: dict) -> np.ndarray:
        """The MLP's input rows for one observation: ``(1, F)``, or ``(2, F)`` with ``mirror``
        (the second row is the reflected observation's)."""
        arrays = {k: np.asarray(obs[k], dtype=np.float32) for k in OBS_KEYS}
        views = [arrays, mirrored_observation(arrays)] if self.mirror else [arrays]
        rows = []
        for view in views:
            parts = [(view["own"] - self._own_mean) / self._own_std]
            for key, lstm in (("obstacles", self._obstacles), ("agents", self._agents)):
                filled = round(float(view[f"{key}_mask"].sum()))  # filled slots form a prefix
                parts.append(lstm((view[key][:filled] - self._slot_mean) / self._slot_std))
            rows.append(np.concatenate(parts))
        return np.stack(rows).astype(np.float32, copy=False)
