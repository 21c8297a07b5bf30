"""Offline: which polynomial estimator predicts a trefoil best after it is lost."""

import sys

import numpy as np

from primer_env.core.obstacles import TrefoilObstacles

rng = np.random.default_rng(0)
N = 600
SIG = float(sys.argv[1]) if len(sys.argv) > 1 else 0.02
obs = TrefoilObstacles(
    center=np.zeros((N, 3)),
    scale=rng.uniform(1, 2, (N, 3)),
    offset=rng.uniform(0, 2 * np.pi, N),
    slower=np.full(N, 3.0),
    size=np.full((N, 3), 0.5),
)
t_lost = rng.uniform(3.0, 20.0, N)
ages = [0.0, 0.25, 0.5, 1.0]
H = float(sys.argv[2])


def study(deg, win, ext, keep=None, rate=20.0):
    keep = deg if keep is None else keep
    k = round(win * rate) + 1
    dts = -np.arange(k)[::-1] / rate  # relative to t_last
    out = {}
    # history
    T = t_lost[:, None] + dts[None, :]
    P = np.stack([obs.position(T[i])[:, i] for i in range(N)])  # (N, k, 3)
    P = P + rng.normal(0, SIG, P.shape)
    V = dts[:, None] ** np.arange(deg + 1)
    coef = np.linalg.lstsq(V, P.transpose(1, 0, 2).reshape(k, -1), rcond=None)[0].reshape(deg + 1, N, 3)
    coef = coef[: keep + 1]
    for a in ages:
        h = a + np.linspace(0, H, 21)
        s = np.minimum(h, ext)
        pr = np.einsum("mk,kni->nmi", s[:, None] ** np.arange(keep + 1), coef)
        tr = np.stack([obs.position(t_lost[i] + h)[:, i] for i in range(N)])
        e = np.linalg.norm(pr - tr, axis=-1).max(axis=1)
        out[a] = e
    return out


def show(name, r):
    print(
        f"{name:32s} "
        + "  ".join(f"age {a}: {np.median(r[a]):.2f}/{np.percentile(r[a], 90):.2f}" for a in ages),
        flush=True,
    )


show("deg2 win1 ext1 (default)", study(2, 1.0, 1.0))
for deg, win, ext, keep in [
    (2, 0.5, 1.0, 2),
    (2, 0.75, 1.0, 2),
    (2, 1.0, 0.5, 2),
    (2, 1.0, 0.75, 2),
    (3, 1.5, 1.0, 3),
    (3, 2.0, 1.0, 3),
    (3, 2.0, 0.75, 3),
    (3, 2.5, 1.0, 3),
    (3, 3.0, 1.0, 3),
    (3, 2.0, 1.0, 2),
    (3, 1.5, 1.0, 2),
    (3, 2.5, 1.0, 2),
    (1, 0.5, 1.0, 1),
    (1, 0.3, 1.0, 1),
]:
    show(f"deg{deg}->{keep} win{win} ext{ext}", study(deg, win, ext, keep))
