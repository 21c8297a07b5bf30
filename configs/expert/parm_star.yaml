# PARM*: total time and separating planes are decision variables. The drone's camera, limits and
# size are the env's (primer_env.core.vehicle; expert.FIELD=... overrides them, logged).
variant: parm_star
num_trajs: 1            # the paper's "# trajs": 1 or 6
extra_guesses: 4        # more guesses tried when some fail
weights:                # panther.yaml's, but time (0.001 there): see CostWeights
  jerk: 0.0
  yaw: 0.01
  fov: 100.0
  final: 100.0
  time: 2.0
planning_radius: 10.0   # m
margin: 0.15            # m, localization bounds + prediction-fit error
prediction_margin: 0.0  # m, obstacles only: the tracks' prediction error (see ExpertConfig)
time_factor: 1.1        # PARM only
elliptic_fov: false     # true: the FOV term in the frustum's elliptic cone (docs/design.md)
fov_samples: 29         # Simpson samples (odd; the original used 28)
obstacle_samples: 2     # per segment, each swept over its share of the segment
max_iter: 200
max_cpu_time: 1.0       # s per IPOPT solve -> status "timeout"
tol: 1.0e-6
deadline: 10.0          # s per label, problem building and every solve included
solve_processes: 1      # processes solving the guesses side by side (same labels; 1 where every core labels)
