"""The student as it flies: a read-only inference copy of a :class:`StudentPolicy`.

``precision="int8"`` (the default) runs the MLP dynamically quantized (int8 weights, per-tensor
scales, activations quantized per forward; ``torch.ao.quantization``). Its outputs move by a few
1e-2 at most from the float32 ones (within [-1, 1]). It is the default because it is what the
training runs flew and validated their rounds with, and what every published figure flew.
``precision="fp32"`` keeps the trained weights exactly.

Every observation goes through :class:`~primer_il.single_forward.SingleForward` on its own:
compiled slot LSTMs over the filled slots and an MLP that reads only the weight rows of the
nonzero (post-ReLU) activations, in either precision (the int8 one computed as ``torch`` computes
a forward of that one observation, bit for bit as measured). So a drone's candidates are what it
would compute alone, on board: they do not depend on which other drones replan in the same step
(torch's batched int8 forward chose one activation scale for the whole batch, which coupled
them), and per drone this is faster than the batched forward at 1 to 32 drones.
:meth:`InferencePolicy.batched` keeps
torch's batched forward, for comparison (nothing in flight or training calls it).

With ``mirror`` the network also answers each observation reflected y -> -y (an exact symmetry of
the problem, :mod:`primer_il.augment`), and those K candidates, reflected back, follow the K
direct ones: ``2K`` candidates per observation, so that the selection gets a second, differently
erring estimate of each expert answer to choose from.
"""

from __future__ import annotations

import copy
import warnings
from typing import Literal

import numpy as np
import torch
from torch import nn

from primer_il.augment import mirrored_observation, reflected_actions
from primer_il.device import resolve_device
from primer_il.policy import StudentPolicy, batch_observations
from primer_il.single_forward import SingleForward

Precision = Literal["fp32", "int8"]
PRECISIONS: tuple[str, ...] = ("fp32", "int8")
#: What flies unless told otherwise (see the module docstring).
DEFAULT_PRECISION: Precision = "int8"


def quantized(mlp: nn.Module) -> nn.Module:
    """A copy of ``mlp`` (left unchanged) with every ``nn.Linear`` dynamically quantized to int8."""
    with warnings.catch_warnings():  # the eager API is marked deprecated but is what runs on CPU
        warnings.simplefilter("ignore")
        from torch.ao.quantization import quantize_dynamic

        return quantize_dynamic(mlp, {nn.Linear}, dtype=torch.qint8, inplace=False).eval()


def _require_some(observations: list[dict]) -> int:
    """``len(observations)``; raises ``ValueError`` for an empty list."""
    if not observations:
        raise ValueError("observations must hold at least one observation")
    return len(observations)


class InferencePolicy:
    """Observations (env dicts) to candidates ``(n, K, 22)`` in [-1, 1], float64, or
    ``(n, 2K, 22)`` with ``mirror`` (see the module docstring).

    Args:
        policy: the trained student; it is copied, so later training does not change this one.
        precision: ``"int8"`` (quantized MLP, the default) or ``"fp32"`` (the trained weights).
        mirror: also propose the reflected observation's candidates, reflected back.
        device: ``"cpu"`` (the default: one observation's compiled forward beats a GPU's launch
            latency) or ``"cuda"``/``"auto"`` (:mod:`primer_il.device`): on a GPU the fp32
            weights run torch's batched forward, the same candidates to float rounding.
    """

    def __init__(
        self,
        policy: StudentPolicy,
        precision: Precision = DEFAULT_PRECISION,
        mirror: bool = False,
        device: str = "cpu",
    ) -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        if not isinstance(mirror, bool):
            raise ValueError(f"mirror must be true or false, got {mirror!r}")
        self.device = resolve_device(device)
        if self.device.type != "cpu" and precision == "int8":
            raise ValueError(
                f"precision=int8 runs on the CPU only (torch's dynamic quantization); with device={device} "
                "give precision=fp32"
            )
        self.precision = precision
        self.mirror = mirror
        self.policy = copy.deepcopy(policy).to("cpu").eval()
        self.num_candidates = policy.config.num_candidates
        if precision == "int8":
            self.policy.mlp = quantized(self.policy.mlp)
        self._single = SingleForward(self.policy, mirror)
        on_gpu = self.device.type != "cpu"
        self._on_device = copy.deepcopy(self.policy).to(self.device) if on_gpu else self.policy

    @torch.inference_mode()
    def __call__(self, observations: list[dict]) -> np.ndarray:
        if self.device.type != "cpu":
            return self.batched(observations)
        _require_some(observations)
        out = torch.tanh(torch.from_numpy(np.stack([self._single.outputs(o) for o in observations])))
        return self._candidates(out.numpy())

    @torch.inference_mode()
    def batched(self, observations: list[dict]) -> np.ndarray:
        """As calling it, but through the policy's batched ``torch`` forward: the same candidates in
        fp32 (to float rounding); in int8 one activation scale serves the whole batch, so a
        drone's candidates move a little with the rest of the batch."""
        n = _require_some(observations)
        if self.mirror:
            observations = [*observations, *(mirrored_observation(o) for o in observations)]
        batch = {k: v.to(self.device) for k, v in batch_observations(observations).items()}
        out = self._on_device(batch).cpu().numpy()  # direct rows, then mirrored
        return self._candidates(out.reshape(self._single.rows, n, -1).transpose(1, 0, 2))

    def _candidates(self, out: np.ndarray) -> np.ndarray:
        """``(n, rows, K * 22)`` network outputs (after the tanh) to the candidates."""
        n, rows = out.shape[:2]
        out = np.clip(out.astype(np.float64), -1.0, 1.0).reshape(n, rows, self.num_candidates, -1)
        if not self.mirror:
            return out[:, 0]
        return np.concatenate([out[:, 0], reflected_actions(out[:, 1])], axis=1)
