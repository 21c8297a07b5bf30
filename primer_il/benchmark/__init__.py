"""The benchmark: the paper's tables regenerated beside ours (``python -m primer_il.benchmark``).

Modules: ``config`` (the Hydra schema and its validation), ``suites`` (what each suite flies or
times), ``episodes`` (the resumable episode log), ``report`` (result files), ``figures`` (PNGs),
``video`` (a GIF of one episode) and ``paper`` (the paper's numbers).
"""
