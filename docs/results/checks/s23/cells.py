"""The environments of the s23 check scripts: ``single`` is ``paper_single``'s trefoil with the
env's fixed latency (0.15 s); ``1`` / ``3`` are drones in ``paper_multi``'s exchange (measured
latency, deconfliction on)."""


def env_kwargs(cell: str) -> dict:
    if cell == "single":
        return dict(scenario="single_trefoil", max_time=30.0, compute_latency=0.15)
    return dict(scenario="position_exchange", num_drones=int(cell), num_obstacles=2, radius=3.0,
                obstacle_size=0.5, v_max=2.0, a_max=10.0, j_max=30.0, latency_mode="measured",
                deconfliction=True, max_time=30.0)  # fmt: skip
