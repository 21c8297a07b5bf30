"""Exported policy files (TorchScript, ONNX) against the eager StudentPolicy, and the CLI's errors.

A small random policy (saved with ``checkpoint.save``) is exported by the module's functions; the
shipped policy is exported once per format through the command line. Every file is loaded the way
a user would (``torch.jit.load`` / ``onnxruntime``) and compared with the eager policy on
observations with no filled slot, all slots filled and mixed counts, including empty slot axes.
"""

import contextlib
import hashlib
import io
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from primer_env.observation import OWN_DIM, SLOT_DIM
from primer_il import checkpoint, export
from primer_il.policy import PolicyConfig, StudentPolicy

TOLERANCE = 1e-4
NAMES = ("own", "obstacles", "obstacles_mask", "agents", "agents_mask")
# (batch, obstacle slots, agent slots, which slots are filled)
# TorchScript is deprecated in torch 2.13 (it still works, and is what was asked for here).
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.:DeprecationWarning")
CASES = [
    (1, 4, 4, "none"),
    (1, 4, 4, "all"),
    (3, 4, 4, "none"),
    (3, 4, 4, "all"),
    (6, 4, 3, "mixed"),
    (2, 0, 0, "none"),  # empty slot axes
    (4, 6, 0, "mixed"),
    (5, 1, 7, "mixed"),
]


def observations(rng: np.random.Generator, batch: int, num_obs: int, num_agents: int, filled: str) -> dict:
    """Valid observations (filled slots first, zero padding); ``mixed`` has an empty and a full row."""

    def group(num: int) -> tuple[np.ndarray, np.ndarray]:
        counts = {"none": np.zeros(batch, int), "all": np.full(batch, num)}.get(filled)
        if counts is None:
            counts = rng.integers(0, num + 1, batch)
            counts[0], counts[-1] = 0, num
        mask = (np.arange(num)[None] < counts[:, None]).astype(np.float32)
        slots = rng.uniform(-1, 1, (batch, num, SLOT_DIM)).astype(np.float32) * mask[..., None]
        return slots, mask

    obstacles, obstacles_mask = group(num_obs)
    agents, agents_mask = group(num_agents)
    own = rng.uniform(-1, 1, (batch, OWN_DIM)).astype(np.float32)
    return dict(zip(NAMES, (own, obstacles, obstacles_mask, agents, agents_mask), strict=True))


def eager(policy: StudentPolicy, obs: dict) -> np.ndarray:
    with torch.inference_mode():
        return policy({k: torch.from_numpy(v) for k, v in obs.items()}).numpy()


def load(path: Path, fmt: str):
    """The file as a user runs it: numpy observations in, ``(B, K, 22)`` out."""
    if fmt == "torchscript":
        module = torch.jit.load(str(path))
        return lambda obs: module(*(torch.from_numpy(obs[k]) for k in NAMES)).detach().numpy()
    ort = pytest.importorskip("onnxruntime")
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == list(NAMES)
    return lambda obs: session.run(None, obs)[0]


def max_diff(run, policy: StudentPolicy) -> float:
    rng = np.random.default_rng(7)
    worst = 0.0
    for case in CASES:
        obs = observations(rng, *case)
        got, want = run(obs), eager(policy, obs)
        assert got.shape == want.shape == (case[0], policy.config.num_candidates, 22), case
        worst = max(worst, float(np.abs(got - want).max()))
    return worst


def time_one(run, fmt: str) -> None:
    obs = observations(np.random.default_rng(0), 1, 4, 4, "all")
    for _ in range(5):
        run(obs)
    times = []
    for _ in range(50):
        started = time.perf_counter()
        run(obs)
        times.append(time.perf_counter() - started)
    print(f"{fmt}: median {np.median(times) * 1e3:.3f} ms per inference at batch 1")


def needs_onnx(fmt: str) -> None:
    if fmt == "onnx":
        for module in ("onnxruntime", "onnx", "onnxscript"):
            pytest.importorskip(module)


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> tuple[StudentPolicy, Path]:
    """A small random policy with non-trivial input statistics, saved and loaded back."""
    torch.manual_seed(0)
    policy = StudentPolicy(PolicyConfig(num_candidates=3, lstm_hidden=8, mlp_hidden=32, mlp_layers=2))
    with torch.no_grad():
        policy.own_mean.uniform_(-0.2, 0.2)
        policy.own_std.uniform_(0.5, 2.0)
        policy.slot_mean.uniform_(-0.2, 0.2)
        policy.slot_std.uniform_(0.5, 2.0)
    path = tmp_path_factory.mktemp("small") / "small.pt"
    checkpoint.save(path, policy)
    return checkpoint.load_policy(path), path


@pytest.fixture(scope="module")
def small_torchscript(small, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("small_ts") / "small.torchscript.pt"
    export.export_torchscript(small[0], path)
    return path


def test_small_torchscript_equals_eager(small, small_torchscript):
    run = load(small_torchscript, "torchscript")
    diff = max_diff(run, small[0])
    print(f"small torchscript: max |diff| {diff:.2g}")
    assert diff < TOLERANCE
    time_one(run, "small torchscript")


def test_the_comparison_catches_a_perturbed_weight(small, small_torchscript):
    run = load(small_torchscript, "torchscript")
    # A weight of either LSTM, of the MLP or of the input normalization moved by 1e-2: the
    # comparison must see it.
    for name in ("obstacles.lstm.weight_ih_l0", "agents.lstm.weight_hh_l0", "mlp.0.bias", "slot_std"):
        perturbed = StudentPolicy(small[0].config)
        state = small[0].state_dict()
        state[name] = state[name] + 0.01
        perturbed.load_state_dict(state)
        assert max_diff(run, perturbed.eval()) > TOLERANCE, name


@pytest.fixture(scope="module", params=["torchscript", "onnx"])
def shipped(request, tmp_path_factory) -> tuple[str, Path, str]:
    """The shipped policy (the default checkpoint) exported by the command line's ``main``, in this
    process (a second interpreter would add seconds of imports): format, file, what it printed."""
    fmt = request.param
    needs_onnx(fmt)
    out = tmp_path_factory.mktemp(f"shipped_{fmt}") / f"primer{export.SUFFIXES[fmt]}"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        export.main([f"format={fmt}", f"out={out}", "timing_runs=50"])
    return fmt, out, printed.getvalue()


def test_shipped_policy_export_equals_eager(shipped):
    fmt, out, stdout = shipped
    print(stdout)
    lines = stdout.splitlines()
    assert lines[0].startswith(f"wrote {out} ({fmt}") and lines[-1].startswith("timing: median ")
    info = json.loads(export.sidecar_path(out).read_text())
    assert info["source_sha256"] == hashlib.sha256(checkpoint.PRETRAINED.read_bytes()).hexdigest()
    assert info["num_candidates"] == 6 and [i["name"] for i in info["inputs"]] == list(NAMES)
    assert info["outputs"][0]["shape"] == ["batch", 6, 22]
    assert info["max_abs_diff_vs_eager"] < TOLERANCE and info["latency_ms"] > 0
    run = load(out, fmt)
    policy = checkpoint.load_policy()
    diff = max_diff(run, policy)
    print(f"shipped {fmt}: max |diff| {diff:.2g}")
    assert diff < TOLERANCE
    time_one(run, f"shipped {fmt}")


def test_the_file_runs_without_primer(shipped, tmp_path):
    fmt, out, _ = shipped
    obs = observations(np.random.default_rng(3), 3, 4, 2, "mixed")
    np.savez(tmp_path / "obs.npz", **obs)
    load_and_run = {
        "torchscript": "import torch; m = torch.jit.load(path); "
        "y = m(*(torch.from_numpy(obs[k]) for k in names)).detach().numpy()",
        "onnx": "import onnxruntime as ort; "
        "y = ort.InferenceSession(path).run(None, {k: obs[k] for k in names})[0]",
    }[fmt]
    script = (
        f"import sys, numpy as np; path = {str(out)!r}; names = {list(NAMES)!r}; "
        f"obs = dict(np.load('obs.npz')); {load_and_run}; np.save('y.npy', y); "
        "assert not [m for m in sys.modules if m.split('.')[0] in ('primer_il', 'primer_env', 'experts')]"
    )
    # -I and another working directory, so that nothing puts the repository on sys.path; the
    # script's last line checks that loading and running the file imported none of its packages.
    proc = subprocess.run([sys.executable, "-I", "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    want = eager(checkpoint.load_policy(), obs)
    assert np.abs(np.load(tmp_path / "y.npy") - want).max() < TOLERANCE


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["format=tflite"], "format"),
        (["formt=onnx"], "formt"),
        (["max_agents=-1"], "max_agents"),
        (["timing_runs=many"], "timing_runs"),
    ],
)
def test_a_bad_setting_is_one_line_naming_it(args, names, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        export.main([*args, f"out={tmp_path / 'x.pt'}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("primer_il.export: error: ") and names in err, err
    assert not list(tmp_path.iterdir())


def test_a_missing_checkpoint_is_one_line(capsys, tmp_path):
    missing = tmp_path / "nope.pt"
    with pytest.raises(SystemExit) as exc:
        export.main([f"checkpoint={missing}", f"out={tmp_path / 'x.pt'}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(missing) in err and "does not exist" in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_file_that_fails_the_check_is_not_written(small, monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(export, "max_difference", lambda *args: 0.5)
    out = tmp_path / "bad.torchscript.pt"
    with pytest.raises(SystemExit) as exc:
        export.main([f"checkpoint={small[1]}", f"out={out}"])
    assert exc.value.code == 1
    assert "differs from the eager policy by 0.5" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # neither the file, nor its sidecar, nor a temporary


def test_an_out_that_is_a_directory_is_one_line(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        export.main([f"out={tmp_path}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out=" in err and "is a directory" in err, err
