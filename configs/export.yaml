# python -m primer_il.export [checkpoint=PATH] [format=torchscript|onnx] [out=PATH]
#   [max_obstacles=4] [max_agents=4] [timing_runs=200] [threads=1]
# The fields, defaults and checks are primer_il.export.ExportConfig's.
defaults:
  - export_schema
  - _self_
