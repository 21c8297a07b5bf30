"""Fault injection: random kills and damages of training runs, benchmark runs and episode logs.

    python tests/primer_il/fault_campaign.py --trials 200 --out docs/results/faults

Every trial draws one fault and checks its outcome against an uninterrupted reference:

- ``train_kill``: a tiny training run SIGKILLed at a random named point (:mod:`primer_il.faults`)
  or after a random number of seconds, resumed (and perhaps killed again) until it finishes; it
  must end with the reference's data and policy.
- ``train_damage``: one file of a finished or half-finished run deleted, truncated, given a
  flipped byte or emptied, then resumed: the run must either end as the reference or stop with a
  one-line error (naming the file, for the run's own records) and leave every file as it was.
- ``bench_kill``: a quick benchmark SIGKILLed after a random time and resumed: its episodes must
  be the reference's, none twice.
- ``log_damage``: an episode log with random lines torn, changed, emptied or garbled: every
  intact line must be kept, every damaged one skipped and reported.

A *silent loss* is an outcome that is neither: an exit 0 with other data, a loss of kept data, or
a failure that explains nothing. The summary (``summary.json``, ``README.md``) counts outcomes per
kind; the script exits 1 if any trial was a silent loss. ``test_fault_injection.py`` runs a few
trials of each kind in CI. The table of bad settings and their messages (``settings.md``) comes
from :func:`bad_settings`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from training_runs import TINY, assert_same_run, manifest, train_cli

#: The named points a serial run passes through, and how many passes of each to draw from.
KILL_PASSES = {"rollout": 30, "labeling": 20, "shard_write": 2, "manifest_write": 2,
               "checkpoint_write": 3, "state_write": 2}  # fmt: skip
#: Files of a run that a damage trial may hit (a round's shard and checkpoint: both rounds).
RUN_FILES = ("state.json", "shards/manifest.json", "shards/round_000.npz", "shards/round_001.npz",
             "checkpoints/round_000.pt", "checkpoints/round_001.pt", "policy.pt",
             ".hydra/overrides.yaml")  # fmt: skip
#: The run's own records: a damage to one of them must be named in the error.
RECORDS = RUN_FILES[:6]
DAMAGES = ("delete", "truncate", "flip", "empty")
#: A benchmark of 60 PRIMER episodes (about 20 s), with a fixed latency so that two runs fly alike.
BENCH = ["suite=paper_single", "publish=false", "suite.video=false", "suite.env.latency_mode=fixed",
         "suite.planners=[{name: primer, trajs: 6}]", "seeds=60"]  # fmt: skip
#: A trial's temporary directory as it appears in the messages.
_TRIAL_DIR = re.compile(r"/\S*?/faults-[^/\s]+/(tmp[^/\s]+/)?(run|bench)")
#: Episode fields measured on the wall clock: they differ between any two runs.
TIMED = ("compute_time_median_ms", "compute_time_mean_ms", "compute_times_ms")


def _env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PRIMER_KILL")}
    return {**env, **extra}


def digests(run: Path) -> dict[str, str]:
    """The run's data and records (not its logs, events or Hydra's copy of the config, which
    every start rewrites)."""
    skip = ("tb", ".hydra")
    return {
        str(p.relative_to(run)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(run.rglob("*"))
        if p.is_file() and not set(skip) & set(p.relative_to(run).parts) and p.suffix != ".log"
    }


def _damage(path: Path, how: str, rng: random.Random) -> None:
    if how == "delete":
        path.unlink()
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "truncate":
        data = path.read_bytes()
        path.write_bytes(data[: rng.randrange(len(data))])
    else:
        data = bytearray(path.read_bytes())
        at = rng.randrange(len(data))
        data[at] ^= 1 << rng.randrange(8)
        path.write_bytes(bytes(data))


# -- training ------------------------------------------------------------------------------
def make_reference(root: Path) -> Path:
    """An uninterrupted tiny run."""
    reference = root / "reference"
    proc = train_cli(*TINY, f"hydra.run.dir={reference}", timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    return reference


def make_half(reference: Path, half: Path) -> Path:
    """A copy of the finished ``reference`` as a kill after its round 0 leaves it."""
    import torch

    from primer_il.dataset import read_sealed_json, write_sealed_json

    shutil.copytree(reference, half)
    state = read_sealed_json(half / "state.json")
    state["completed_rounds"], state["history"] = 1, state["history"][:1]
    state["step"] = torch.load(half / "checkpoints" / "round_000.pt", weights_only=False)["step"]
    state.pop("final_round", None)
    write_sealed_json(half / "state.json", state)
    write_sealed_json(half / "shards" / "manifest.json", {"shards": manifest(half)[:1]})
    for name in ("shards/round_001.npz", "checkpoints/round_001.pt", "policy.pt"):
        (half / name).unlink()
    return half


def _same_run(run: Path, reference: Path) -> str:
    try:
        assert_same_run(run, reference)
    except AssertionError as exc:
        return f"differs from the reference: {str(exc)[:200]}"
    return ""


def train_kill_chain(reference: Path, work: Path, rng: random.Random, kills: int) -> list[dict]:
    """Up to ``kills`` kills of one run; each a trial record (the last one judges the whole run)."""
    run, records = work / "run", []
    for n in range(kills + 1):
        args = [*TINY, f"hydra.run.dir={run}"] if n == 0 else [f"resume={run}"]
        env, timer = _env(), None
        if n < kills:
            if rng.random() < 0.5:
                point = rng.choice(sorted(KILL_PASSES))
                env["PRIMER_KILL_AT"] = f"{point}:{rng.randint(1, KILL_PASSES[point])}"
                fault = env["PRIMER_KILL_AT"]
            else:
                timer = rng.uniform(3.0, 40.0)
                fault = f"SIGKILL after {timer:.1f} s"
        else:
            fault = "none (final resume)"
        proc = _train(args, env, timer)
        if proc.returncode == 0:
            if n < kills:
                fault = f"none ({fault} did not fire: the run finished first)"
            why = _same_run(run, reference)
            done = f"finished after {n} kill(s), same data and policy"
            records.append({"kind": "train_kill", "fault": fault, "outcome": "silent" if why else "resumed",
                            "detail": why or done})  # fmt: skip
            return records
        if proc.returncode != -signal.SIGKILL:
            records.append({"kind": "train_kill", "fault": fault, "outcome": "silent",
                            "detail": f"exit {proc.returncode}: {proc.stderr.strip()[-300:]}"})  # fmt: skip
            return records
        records.append({"kind": "train_kill", "fault": fault, "outcome": "killed", "detail": ""})
    return records


def _train(args: list[str], env: dict, kill_after: float | None) -> subprocess.CompletedProcess:
    if kill_after is None:
        return train_cli(*args, env=env, timeout=900)
    proc = subprocess.Popen(
        [sys.executable, "-m", "primer_il.train", *args], env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        out, err = proc.communicate(timeout=kill_after)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGKILL)
        out, err = proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def train_damage(reference: Path, half: Path, work: Path, rng: random.Random) -> dict:
    source = rng.choice((reference, half))
    run = work / "run"
    shutil.copytree(source, run)
    name = rng.choice([f for f in RUN_FILES if (run / f).exists()])
    how = rng.choice(DAMAGES)
    _damage(run / name, how, rng)
    fault = f"{how} {name} of the {'finished' if source == reference else 'half-finished'} run"
    before = digests(run)
    proc = train_cli(f"resume={run}", env=_env(), timeout=900)
    record = {"kind": "train_damage", "fault": fault}
    if proc.returncode == 0:
        why = _same_run(run, reference)
        return {**record, "outcome": "silent" if why else "resumed", "detail": why or "same data and policy"}
    lines = proc.stderr.strip().splitlines()
    last = lines[-1] if lines else ""
    after = digests(run)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    named = Path(name).name in last or name not in RECORDS
    if proc.returncode in (1, 2) and last.startswith("primer_il.train: error:") and named and not changed:
        return {**record, "outcome": "stopped", "detail": last[len("primer_il.train: error: ") :][:300]}
    detail = f"exit {proc.returncode}, changed {changed}: {last[:300]}"
    return {**record, "outcome": "silent", "detail": detail}


# -- benchmark -----------------------------------------------------------------------------
def _episodes(run: Path) -> dict[tuple[str, int], dict]:
    from primer_il.benchmark.episodes import EpisodeLog

    log = EpisodeLog(run / "episodes.jsonl")
    return {key: {k: v for k, v in r.items() if k not in TIMED} for key, r in log._done.items()}


def _bench(args: list[str], kill_after: float | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "primer_il.benchmark", *BENCH, *args]
    proc = subprocess.Popen(cmd, env=_env(), text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        out, err = proc.communicate(timeout=kill_after if kill_after is not None else 900)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGKILL)
        out, err = proc.communicate()
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def bench_reference(root: Path) -> Path:
    run = root / "bench_reference"
    proc = _bench([f"run_dir={run}"])
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    return run


def bench_kill(reference: Path, work: Path, rng: random.Random) -> dict:
    run = work / "bench"
    after = rng.uniform(3.0, 15.0)
    first = _bench([f"run_dir={run}"], kill_after=after)
    fault = f"SIGKILL after {after:.1f} s" if first.returncode == -signal.SIGKILL else "none (finished first)"
    kept = _episodes(run) if (run / "episodes.jsonl").exists() else {}
    second = _bench([f"run_dir={run}"])
    record = {"kind": "bench_kill", "fault": fault}
    if second.returncode != 0:
        return {
            **record,
            "outcome": "silent",
            "detail": f"resume exit {second.returncode}: {second.stderr[-300:]}",
        }
    ours, theirs = _episodes(run), _episodes(reference)  # reading refuses an episode logged twice
    lost = [k for k in kept if ours.get(k) != kept[k]]
    if ours != theirs or lost:
        return {**record, "outcome": "silent", "detail": f"episodes differ from the reference (lost {lost})"}
    return {
        **record,
        "outcome": "resumed",
        "detail": f"{len(kept)} episodes kept, {len(ours) - len(kept)} flown",
    }


# -- episode logs --------------------------------------------------------------------------
def log_damage(work: Path, rng: random.Random) -> dict:
    from primer_il.benchmark.episodes import EpisodeLog

    path = work / "episodes.jsonl"
    log = EpisodeLog(path)
    count = rng.randint(5, 60)
    for seed in range(count):
        log.add("cell", seed, {"success": float(rng.random() < 0.5), "cost": rng.uniform(0, 100)})
    original = dict(log._done)
    lines = path.read_bytes().splitlines(keepends=True)
    hit = rng.sample(range(count), rng.randint(1, min(5, count)))
    kinds = []
    for i in hit:
        how = rng.choice(("tear", "flip", "empty", "garbage"))
        kinds.append(how)
        if how == "tear":
            lines[i] = lines[i][: rng.randrange(1, len(lines[i]) - 1)] + (b"\n" if i < count - 1 else b"")
        elif how == "flip":
            data = bytearray(lines[i])
            at = rng.randrange(len(data) - 1)  # not the newline
            data[at] ^= 1 << rng.randrange(7)
            if data[at] == 10:  # a flip into a newline splits the line: both halves are damaged
                data[at] = ord("#")
            lines[i] = bytes(data)
        elif how == "empty":
            lines[i] = b"\n"
        else:
            lines[i] = bytes(rng.randrange(32, 127) for _ in range(rng.randint(1, 80))) + b"\n"
    path.write_bytes(b"".join(lines))
    fault = f"{len(hit)} of {count} lines: {', '.join(kinds)}"
    record = {"kind": "log_damage", "fault": fault}
    try:
        again = EpisodeLog(path)
    except ValueError as exc:
        return {**record, "outcome": "stopped", "detail": str(exc)[:300]}
    skipped = {n for n, _ in again.skipped}
    lost = [i for i in range(count) if i not in hit and again.get("cell", i) != original.get(("cell", i))]
    wrong = [i for i in hit if again.get("cell", i) not in (None, original[("cell", i)])]
    unreported = [i for i in hit if again.get("cell", i) is None and i + 1 not in skipped]
    if lost or wrong or unreported:
        detail = f"lost {lost}, read wrong {wrong}, dropped without a word {unreported}"
        return {**record, "outcome": "silent", "detail": detail}
    again.add("cell", count, {"success": 1.0, "cost": 0.0})
    if EpisodeLog(path).get("cell", count) is None:
        return {
            "kind": "log_damage",
            "fault": fault,
            "outcome": "silent",
            "detail": "a record after the damage is lost",
        }
    return {**record, "outcome": "resumed", "detail": f"{len(again)} kept, {len(again.skipped)} reported"}


# -- the campaign --------------------------------------------------------------------------
def campaign(
    trials: int, seed: int, root: Path, mix: dict[str, float], log: Callable[[dict], None], workers: int = 2
) -> list[dict]:
    """Inject at least ``trials`` faults, their kinds drawn with weights ``mix``, ``workers`` trials
    at a time; returns the trial records. Each trial has its own seed, drawn from ``seed``."""
    rng = random.Random(seed)
    reference = make_reference(root)
    half = make_half(reference, root / "half")
    bench_ref = bench_reference(root) if mix.get("bench_kill") else None
    kinds, weights = zip(*mix.items(), strict=True)

    def trial(kind: str, trial_seed: int) -> list[dict]:
        trial_rng = random.Random(trial_seed)
        with tempfile.TemporaryDirectory(dir=root) as tmp:
            work = Path(tmp)
            if kind == "train_kill":
                return train_kill_chain(reference, work, trial_rng, kills=trial_rng.randint(1, 4))
            if kind == "train_damage":
                return [train_damage(reference, half, work, trial_rng)]
            if kind == "bench_kill":
                return [bench_kill(bench_ref, work, trial_rng)]
            return [log_damage(work, trial_rng)]

    records: list[dict] = []
    with ThreadPoolExecutor(workers) as pool:
        while (missing := trials - sum(not r["fault"].startswith("none") for r in records)) > 0:
            batch = [(rng.choices(kinds, weights)[0], rng.randrange(2**32)) for _ in range(missing)]
            for new in pool.map(lambda spec: trial(*spec), batch):
                for record in new:
                    records.append(record)
                    log(record)
    return records


def summary(records: list[dict]) -> dict:
    counts: dict[str, Counter] = {}
    for r in records:
        counts.setdefault(r["kind"], Counter())[r["outcome"]] += 1
    faults = sum(1 for r in records if not r["fault"].startswith("none"))
    silent = sum(r["outcome"] == "silent" for r in records)
    by_kind = {k: dict(v) for k, v in sorted(counts.items())}
    return {"faults": faults, "trials": len(records), "silent": silent, "by_kind": by_kind}


def write(out: Path, records: list[dict], took: float, command: str) -> None:
    """``summary.json`` (every record) and ``README.md`` under ``out``; the trials' temporary
    directories are written ``TRIAL_DIR``, the same in every run."""
    out.mkdir(parents=True, exist_ok=True)
    records = [{**r, "detail": _TRIAL_DIR.sub("TRIAL_DIR", r["detail"]).replace("`", "'")} for r in records]
    s = summary(records)
    (out / "summary.json").write_text(json.dumps({**s, "seconds": round(took), "records": records}, indent=1))
    rows = ["| kind | faults injected | resumed exactly | stopped, named | killed (then resumed) "
            "| silent loss |", "|---|---|---|---|---|---|"]  # fmt: skip
    for kind, c in s["by_kind"].items():
        faults = sum(r["kind"] == kind and not r["fault"].startswith("none") for r in records)
        cells = [faults, *(c.get(k, 0) for k in ("resumed", "stopped", "killed", "silent"))]
        rows.append(f"| {kind} | " + " | ".join(map(str, cells)) + " |")
    silent = [r for r in records if r["outcome"] == "silent"]
    text = [
        "# Fault injection",
        "",
        f"`{command}` ({time.strftime('%Y-%m-%d')}, {took / 60:.0f} min): **{s['faults']} faults injected, "
        f"{s['silent']} silent losses**. A trial is *resumed* when the job ended with the reference's "
        "data, *stopped* when it refused with a one-line error that names the damaged record and "
        "changed no file; *killed* counts the kills of a training run before the resume that judged "
        "it; a trial whose kill did not fire (the job finished first) is a trial but not a fault. "
        "What each kind does: `tests/primer_il/fault_campaign.py`.",
        "",
        *rows,
        "",
        "Stopped trials, one per fault kind (the message the user reads):",
        "",
    ]
    shown = set()
    for r in records:
        key = (r["kind"], r["fault"].split(" ")[0], r["fault"].split(" ")[1] if " " in r["fault"] else "")
        if r["outcome"] == "stopped" and key not in shown:
            shown.add(key)
            text.append(f"- {r['fault']}: `{r['detail'][:220]}`")
    if silent:
        text += ["", "Silent losses:", "", *(f"- {r['kind']}: {r['fault']}: {r['detail']}" for r in silent)]
    (out / "README.md").write_text("\n".join(text) + "\n")


# -- bad settings --------------------------------------------------------------------------
#: Bad settings a user may give, each as the train CLI's overrides.
BAD_SETTINGS = [
    ["env=position_exchange", "env.num_drones=40", "env.radius=0.3"],
    ["env.drone_size=10"],
    ["env.delta_max=3"],
    ["env.obstacle_size=50"],
    ["env.goal_tolerance=1e6"],
    ["env.flight_height=1e12"],
    ["env.compute_latency=1e6"],
    ["env.loc_error_bound=100"],
    ["env.v_max=1e-9"],
    ["env=random", "env.num_drones=100000"],
    ["env.fov_x_deg=200"],
    ["env.sim_dt=0.5"],
    ["env.decision_dt=0.015"],
    ["expert.fov_x_deg=60", "policy.num_candidates=0"],
    ["expert.num_trajs=7"],
    ["expert.margin=5"],
    ["expert.deadline=0"],
    ["expert.limits.v=1e-9"],
    ["dagger.rounds=0"],
    ["dagger.lr=-1"],
    ["dagger.beta_schedule=cosine"],
    ["dagger.eval_seed=5"],
    ["eval_env.fov_x_deg=60"],
    ["seed=-1"],
    ["device=tpu"],
    ["dagger.rouns=3"],
    ["env.max_time=abc"],
    ["executor=nope"],
]


def bad_settings() -> list[tuple[str, str]]:
    """``(overrides, the one-line message)`` of each of :data:`BAD_SETTINGS`, from the train CLI's
    own validation (preflight, composition, settings)."""
    from primer_il.config import GROUPS, TrainConfig, settings_from
    from primer_il.overrides import ConfigError, compose_checked
    from primer_il.train import CONFIG_DIR

    rows = []
    for overrides in BAD_SETTINGS:
        try:
            cfg = compose_checked(list(overrides), CONFIG_DIR, "train", TrainConfig, (*GROUPS, "mix"))
            settings_from(cfg, overrides)
            message = "(accepted)"
        except (ConfigError, ValueError) as exc:
            message = str(exc)
        rows.append((" ".join(overrides), message))
    return rows


def write_settings(out: Path) -> list[tuple[str, str]]:
    rows = bad_settings()
    text = ["# Bad settings and their messages", "",
            "Each row: overrides given to `python -m primer_il.train` and the one line it stops with "
            "(exit 2), before anything runs. Generated by `tests/primer_il/fault_campaign.py`.", "",
            "| overrides | message |", "|---|---|"]  # fmt: skip
    text += [f"| `{o}` | {m.replace('|', '/')} |" for o, m in rows]
    out.mkdir(parents=True, exist_ok=True)
    (out / "settings.md").write_text("\n".join(text) + "\n")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200, help="faults to inject (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2, help="trials run side by side (default 2)")
    parser.add_argument("--out", type=Path, default=Path("runs/faults"), help="where the summary goes")
    args = parser.parse_args()
    if args.trials < 1 or args.workers < 1:
        parser.error(f"--trials and --workers must be >= 1, got {args.trials} and {args.workers}")
    started = time.perf_counter()
    mix = {"train_kill": 0.3, "train_damage": 0.3, "bench_kill": 0.1, "log_damage": 0.3}
    root = Path(tempfile.mkdtemp(prefix="faults-"))
    try:

        def say(r: dict) -> None:
            print(f"{r['kind']:12s} {r['outcome']:8s} {r['fault']}: {r['detail'][:100]}", flush=True)

        records = campaign(args.trials, args.seed, root, mix, say, args.workers)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    command = f"python tests/primer_il/fault_campaign.py --trials {args.trials} --seed {args.seed}"
    write(args.out, records, time.perf_counter() - started, command)
    write_settings(args.out)
    s = summary(records)
    print(f"{s['faults']} faults, {s['silent']} silent losses; wrote {args.out}/README.md")
    sys.exit(1 if s["silent"] else 0)


if __name__ == "__main__":
    main()
