# The paper's "Simulation benchmarking" table: position exchange on a 3 m circle, 0.5 m boxes on
# trefoils, v/a/j limits 2 / 10 / 30, deconfliction on, and latency *measured*: a plan becomes
# available after its real compute time, so a slow planner flies on stale plans.
name: paper_multi
env:
  scenario: position_exchange
  radius: 3.0
  obstacle_size: 0.5
  v_max: 2.0
  a_max: 10.0
  j_max: 30.0
  latency_mode: measured
  deconfliction: true
  max_time: 30.0
cells:
  - {label: "1 agent + 2 obst", num_drones: 1, num_obstacles: 2}
  - {label: "3 agents + 2 obst", num_drones: 3, num_obstacles: 2}
planners:
  - {name: parm, trajs: 1}
  - {name: parm, trajs: 6}
  - {name: parm_star, trajs: 1}
  - {name: parm_star, trajs: 6}
  - {name: primer, trajs: 6}
expert_processes: 2      # an expert solves its guesses in 2 processes (the labels are those of 1)
video: true
quick:
  seeds: 2
  planners:
    - {name: parm_star, trajs: 1}
    - {name: primer, trajs: 6}
