"""``primer_env`` stands alone: it never imports torch or casadi (docs/design.md#packages)."""

from __future__ import annotations

import subprocess
import sys


def test_primer_env_imports_neither_torch_nor_casadi() -> None:
    code = (
        "import sys, primer_env, primer_env.render, primer_env.wrappers.single_agent, "
        "primer_env.bench, primer_env.safety, primer_env.rollout\n"
        "env = primer_env.parallel_env(); env.reset(seed=0); env.step({})\n"
        "print(sorted(m for m in ('torch', 'casadi') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
