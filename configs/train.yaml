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
eval_env:              # held-out evaluation after every round (seeds from dagger.eval_seed)
  scenario: single_trefoil
  max_time: 15.0

hydra:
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
