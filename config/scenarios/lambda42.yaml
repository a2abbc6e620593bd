# Table 4: lambda_{i,1} = 42 on scenario 1.
include: ../paper.yaml
mpc:
  obstacle_weight: 42
