# Uniformly random commands among the 9, drawn from the episode seed.
name: random
