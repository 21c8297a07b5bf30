# Training episodes come from the env group alone.
variants: []
