import inspect
import pickle
import time

import experts.selection as sel
from experts.scene import scene_from_observation

states = pickle.load(open("/tmp/s19/states8.pkl", "rb"))
cfg = sel._default_config()
has_between = "between" in inspect.signature(sel._measure).parameters
kw = {"between": False} if has_between else {}
for o, c in states[:3]:
    sel._measure(scene_from_observation(o), sel._checked(c), cfg, **kw)
for _rep in range(2):
    ts = 0.0
    for o, c in states:
        scene = scene_from_observation(o)
        a = sel._checked(c)
        t0 = time.perf_counter()
        sel._measure(scene, a, cfg, **kw)
        ts += time.perf_counter() - t0
    print(
        f"has_between {has_between}: 12 candidates at the samples: {1e3 * ts / len(states):.3f} ms per call"
    )
