# Section 5.1 without obstacles (Figs. 2a-7a).
include: ../paper.yaml
obstacles: []
