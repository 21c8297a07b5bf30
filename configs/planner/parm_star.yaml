# PARM* (total time and planes optimized), its settings from configs/expert/parm_star.yaml.
name: parm_star
