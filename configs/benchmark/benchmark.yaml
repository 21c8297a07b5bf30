# python -m primer_il.benchmark suite=paper_single|paper_multi|speed|scale [quick=true] [checkpoint=PATH]
defaults:
  - benchmark_schema
  - suite: paper_multi
  - _self_
