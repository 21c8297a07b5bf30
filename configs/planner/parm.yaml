# PARM (fixed total time and separating planes), its settings from configs/expert/parm.yaml.
name: parm
