"""The student's forward for one observation, compiled: the common case in flight (one drone due).

At batch 1 a ``torch`` forward is dominated by fixed per-call costs: one ``nn.LSTM`` call, and per
layer of the MLP a quantized (or float) matrix-vector product with its own set-up (tens of
microseconds per layer, whatever its size). Two facts make a compiled forward cheaper:

- the slot LSTMs run over the filled slots only (a handful), so a small loop beats the call;
- the trained MLP's hidden activations are mostly exact zeros after the ReLU (87-98 % per layer
  for the shipped policy), so a layer only needs the weight rows of its nonzero inputs.
  :func:`_sparse_linear` reads those rows (four at a time, so each output is loaded once per four
  inputs) and skips the rest. In float32 the result is the product up to the order of the sums
  (within about 1e-6 of ``torch``'s); in int8 (:func:`_int8_mlp`) the sums are of integers and
  exact, so the result is ``torch``'s.

The loops are compiled rather than BLAS calls because BLAS results can depend on the operands'
memory alignment in the last bits, which would make a resumed training run fly other paths.
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit
from torch import nn
from torch.ao.nn.quantized.dynamic import Linear as DynamicLinear

from primer_il.augment import OWN_SIGN, SLOT_SIGN
from primer_il.policy import StudentPolicy


@njit(cache=True)
def _lstm_last_hidden(seq, w_ih, w_hh, bias):  # pragma: no cover - compiled
    """Last hidden state of a one-layer LSTM (PyTorch's gate order i, f, g, o) over ``seq
    (n, in)``, zeros when ``n == 0``; ``w_ih (in, 4h)`` and ``w_hh (h, 4h)`` are transposed."""
    hidden = w_hh.shape[0]
    h = np.zeros(hidden, dtype=np.float32)
    c = np.zeros(hidden, dtype=np.float32)
    z = np.empty(4 * hidden, dtype=np.float32)
    for t in range(seq.shape[0]):
        z[:] = bias
        # explicit loops: the array expression z += a * w allocates a temporary per term
        for i in range(seq.shape[1]):
            a = seq[t, i]
            for j in range(4 * hidden):
                z[j] += a * w_ih[i, j]
        for i in range(hidden):
            a = h[i]
            for j in range(4 * hidden):
                z[j] += a * w_hh[i, j]
        for j in range(hidden):
            gate_i = 1.0 / (1.0 + np.exp(-z[j]))
            gate_f = 1.0 / (1.0 + np.exp(-z[hidden + j]))
            gate_o = 1.0 / (1.0 + np.exp(-z[3 * hidden + j]))
            c[j] = gate_f * c[j] + gate_i * np.tanh(z[2 * hidden + j])
            h[j] = gate_o * np.tanh(c[j])
    return h


@njit(cache=True)
def _feature_rows(
    own, obstacles, agents, rows, own_sign, slot_sign, norm, lstm_o, lstm_a
):  # pragma: no cover
    """The MLP's input rows ``(rows, F)`` for one observation (filled slots only); with
    ``rows == 2`` the second row is the reflected observation's (inputs times the sign vectors)."""
    own_mean, own_std, slot_mean, slot_std = norm
    hidden = lstm_o[1].shape[0]
    n_own = own.shape[0]
    out = np.empty((rows, n_own + 2 * hidden), dtype=np.float32)
    for r in range(rows):
        flip = r == 1
        for i in range(n_own):
            x = own[i] * own_sign[i] if flip else own[i]
            out[r, i] = (x - own_mean[i]) / own_std[i]
        start = n_own
        for slots, (w_ih, w_hh, bias) in ((obstacles, lstm_o), (agents, lstm_a)):
            seq = np.empty_like(slots)
            for t in range(slots.shape[0]):
                for i in range(slots.shape[1]):
                    x = slots[t, i] * slot_sign[i] if flip else slots[t, i]
                    seq[t, i] = (x - slot_mean[i]) / slot_std[i]
            out[r, start : start + hidden] = _lstm_last_hidden(seq, w_ih, w_hh, bias)
            start += hidden
    return out


@njit(cache=True)
def _sparse_linear(x, wt, bias, relu):  # pragma: no cover - compiled
    """``x (b, n) @ wt (n, m) + bias``, then the ReLU if ``relu``, reading only the rows of ``wt``
    whose input is nonzero in some row of ``x``."""
    b, n = x.shape
    m = wt.shape[1]
    out = np.empty((b, m), dtype=np.float32)
    for r in range(b):
        out[r] = bias
    active = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        for r in range(b):
            if x[r, i] != 0.0:
                active[k] = i
                k += 1
                break
    whole = k - k % 4
    for p in range(0, whole, 4):
        i0, i1, i2, i3 = active[p], active[p + 1], active[p + 2], active[p + 3]
        w0, w1, w2, w3 = wt[i0], wt[i1], wt[i2], wt[i3]
        for r in range(b):
            a0, a1, a2, a3 = x[r, i0], x[r, i1], x[r, i2], x[r, i3]
            o = out[r]
            for j in range(m):
                o[j] += (a0 * w0[j] + a1 * w1[j]) + (a2 * w2[j] + a3 * w3[j])
    for p in range(whole, k):
        w0 = wt[active[p]]
        for r in range(b):
            a0 = x[r, active[p]]
            o = out[r]
            for j in range(m):
                o[j] += a0 * w0[j]
    if relu:
        for r in range(b):
            for j in range(m):
                out[r, j] = max(out[r, j], np.float32(0.0))
    return out


@njit(cache=True)
def _mlp(x, weights, biases):  # pragma: no cover - compiled
    for layer in range(len(weights)):
        x = _sparse_linear(x, weights[layer], biases[layer], layer < len(weights) - 1)
    return x


#: fbgemm's smallest activation scale (the smallest normal float16).
_SMALL_SCALE = np.float32(6.1e-5)


@njit(cache=True)
def _activation_qparams(x):  # pragma: no cover - compiled
    """Scale and zero point of torch's dynamic int8 quantization of ``x`` on x86 (fbgemm's
    choice of parameters for unsigned 7-bit values, ``reduce_range``), one pair per tensor."""
    qmin, qmax = 0, 127
    lo = min(x.min(), np.float32(0.0))
    hi = max(x.max(), np.float32(0.0))
    scale = np.float32((np.float64(hi) - np.float64(lo)) / (qmax - qmin))
    if scale == 0.0 or np.isinf(np.float32(1.0) / scale):
        scale = np.float32(0.1)
    if scale < _SMALL_SCALE:  # floored, and the range widened to match
        if lo == 0.0:
            hi = _SMALL_SCALE * np.float32(qmax - qmin)
        elif hi == 0.0:
            lo = -_SMALL_SCALE * np.float32(qmax - qmin)
        else:
            amplifier = _SMALL_SCALE / scale
            lo, hi = lo * amplifier, hi * amplifier
        scale = _SMALL_SCALE
    # the zero point from whichever end adds the smaller terms, then nudged to an integer
    from_min, from_max = qmin - lo / np.float64(scale), qmax - hi / np.float64(scale)
    err_min, err_max = abs(qmin) + abs(lo / np.float64(scale)), abs(qmax) + abs(hi / np.float64(scale))
    initial = from_min if err_min < err_max else from_max
    zero_point = qmin if initial < qmin else (qmax if initial > qmax else int(np.rint(initial)))
    return scale, zero_point


@njit(cache=True)
def _int8_mlp(x, weights, weight_scales, biases):  # pragma: no cover - compiled
    """The MLP as torch's dynamically quantized copy computes it (``torch.ao.quantization``, x86):
    per layer, the input quantized to 7-bit unsigned values with one scale and zero point, the
    int8 weights (``weights``, transposed) with one scale each. The integer sums are exact in
    float32 (every partial sum is below 2^24 for inputs of up to 1,040 entries), and the result is
    ``sum * (input scale * weight scale) + bias`` in one rounding, as fbgemm's output stage."""
    for layer in range(len(weights)):
        scale, zero_point = _activation_qparams(x)
        # the quantized input minus the zero point (0 where x is 0 after a ReLU); the rounding
        # as fbgemm's: times the reciprocal, plus the zero point, each rounded to float32
        inverse, offset = np.float32(1.0) / scale, np.float32(zero_point)
        shifted = np.empty_like(x)
        for r in range(x.shape[0]):
            for i in range(x.shape[1]):
                q = min(max(np.rint(offset + x[r, i] * inverse), np.float32(0.0)), np.float32(127.0))
                shifted[r, i] = q - offset
        wt = weights[layer]
        sums = _sparse_linear(shifted, wt, np.zeros(wt.shape[1], dtype=np.float32), False)
        multiplier = np.float64(np.float32(scale * weight_scales[layer]))
        bias = biases[layer]
        relu = layer < len(weights) - 1
        for r in range(sums.shape[0]):
            for j in range(sums.shape[1]):
                v = np.float32(np.float64(sums[r, j]) * multiplier + np.float64(bias[j]))
                sums[r, j] = max(v, np.float32(0.0)) if relu else v
        x = sums
    return x


class SingleForward:
    """A snapshot of ``policy`` (copied: later training does not change it) that answers one
    observation: :meth:`features` (the MLP's input rows) and :meth:`outputs` (before the tanh).

    The MLP is computed as ``policy.mlp`` computes it: float32 ``nn.Linear`` layers, or the
    dynamically quantized int8 layers of :func:`primer_il.inference.quantized`, with the
    quantization scheme of ``torch`` on x86 (fbgemm), whatever the machine: the same bits as
    ``torch`` there (1,004 recorded observations checked, all identical).

    Args:
        policy: the student (an MLP of linear layers with ReLUs between them).
        mirror: also answer the reflected observation (a second row, :mod:`primer_il.augment`).
    """

    def __init__(self, policy: StudentPolicy, mirror: bool = False) -> None:
        self.rows = 2 if mirror else 1
        self._norm = tuple(
            _copy(t) for t in (policy.own_mean, policy.own_std, policy.slot_mean, policy.slot_std)
        )
        self._lstms = tuple(
            (
                _copy(e.lstm.weight_ih_l0.T),
                _copy(e.lstm.weight_hh_l0.T),
                _copy(e.lstm.bias_ih_l0 + e.lstm.bias_hh_l0),
            )
            for e in (policy.obstacles, policy.agents)
        )
        self._own_sign, self._slot_sign = OWN_SIGN.numpy(), SLOT_SIGN.numpy()
        layers = [m for m in policy.mlp if not isinstance(m, nn.ReLU)]
        if all(isinstance(m, nn.Linear) for m in layers):
            self.precision = "fp32"
            self._weights = tuple(_copy(m.weight.T) for m in layers)
            self._biases = tuple(_copy(m.bias) for m in layers)
        elif all(isinstance(m, DynamicLinear) for m in layers):
            self.precision = "int8"
            self._weights, scales = [], []
            for m in layers:
                w = m.weight()
                if (
                    w.qscheme() not in (torch.per_tensor_affine, torch.per_tensor_symmetric)
                    or w.q_zero_point()
                ):
                    raise ValueError(
                        f"int8 layers must have one scale and a zero point of 0, got {w.qscheme()}"
                    )
                if m.in_features * 127 * 127 >= 2**24:  # the float32 sums would no longer be exact
                    raise ValueError(f"int8 layers take at most 1,040 inputs, got {m.in_features}")
                self._weights.append(np.ascontiguousarray(w.int_repr().numpy().T))
                scales.append(w.q_scale())
            self._weights = tuple(self._weights)
            self._weight_scales = np.array(scales, dtype=np.float32)
            self._biases = tuple(_copy(m.bias()) for m in layers)
        else:
            raise ValueError(
                "policy.mlp must hold nn.Linear layers, or dynamically quantized ones, and ReLUs"
            )

    def features(self, obs: dict) -> np.ndarray:
        """``(rows, F)`` float32: the drone's normalized state and the two slot LSTMs' outputs."""
        slots = []
        for key in ("obstacles", "agents"):
            filled = round(float(np.sum(obs[f"{key}_mask"])))  # filled slots form a prefix
            slots.append(np.ascontiguousarray(obs[key][:filled], dtype=np.float32))
        own = np.ascontiguousarray(obs["own"], dtype=np.float32)
        return _feature_rows(
            own, *slots, self.rows, self._own_sign, self._slot_sign, self._norm, *self._lstms
        )

    def outputs(self, obs: dict) -> np.ndarray:
        """``(rows, K * 22)`` float32: the MLP's outputs before the tanh."""
        if self.precision == "int8":
            return _int8_mlp(self.features(obs), self._weights, self._weight_scales, self._biases)
        return _mlp(self.features(obs), self._weights, self._biases)


def _copy(t: torch.Tensor) -> np.ndarray:
    return np.array(t.detach().numpy(), dtype=np.float32, order="C")
