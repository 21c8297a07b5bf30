# python -m primer_il.train [group=option ...] [key=value ...]
# Groups: env/ (training episodes), expert/ (the labeling expert), policy/, dagger/, executor/,
# mix/ (variants of env flown side by side: none, paper).
defaults:
  - train_schema
  - env: single_trefoil
  - expert: parm_star
  - policy: primer
  - dagger: default
  - executor: process
  - mix: paper
  - _self_

seed: 0
torch_threads: 2       # torch threads in the main process (training, the student's forward)
device: auto           # where the network trains: auto (a GPU when torch sees one) | cpu | cuda
rebuild_manifest: false  # with resume=RUN_DIR: list the run's shards again from the files on disk
eval_env:              # held-out evaluation after every round (seeds from dagger.eval_seed)
  scenario: single_trefoil
  max_time: 15.0
  # The drone's camera, limits and size are defined once, by env (primer_env.core.vehicle has
  # their defaults): the validation flights and the expert take them from there. An explicit
  # expert.FIELD=... is kept and logged as an override; one env for labels and flights else.
  fov_x_deg: ${env.fov_x_deg}
  fov_y_deg: ${env.fov_y_deg}
  fov_depth: ${env.fov_depth}
  drone_size: ${env.drone_size}
  v_max: ${env.v_max}
  a_max: ${env.a_max}
  j_max: ${env.j_max}
  yaw_rate_max: ${env.yaw_rate_max}
expert:
  fov_x_deg: ${env.fov_x_deg}
  fov_y_deg: ${env.fov_y_deg}
  drone_size: ${env.drone_size}
  limits:
    v: ${env.v_max}
    a: ${env.a_max}
    j: ${env.j_max}
    yaw_rate: ${env.yaw_rate_max}

hydra:
  help:
    app_name: primer_il.train
    template: |-
      python -m primer_il.train [GROUP=OPTION ...] [KEY=VALUE ...] [-m] [--cfg job] [--info]

      Train PRIMER's student by DAgger from PARM* (docs/training.md). Outputs go to
      runs/<date>/<time>/ (hydra.run.dir=DIR to choose); resume=RUN_DIR continues a killed run;
      -m KEY=A,B sweeps; --cfg job prints the composed config; tensorboard --logdir runs watches.

      Config groups: env (position_exchange, random, single_trefoil), expert (parm, parm_star),
      policy (primer), dagger (default, tiny), executor (process, ray, serial), mix (none, paper).

      The settings, with the overrides given:

      $CONFIG
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  job_logging:             # train.log gets the round summaries (the console has them from tqdm)
    root:
      handlers: [file]
    loggers:
      tensorboard:         # its event reader's INFO lines are about its own bookkeeping
        level: WARNING
