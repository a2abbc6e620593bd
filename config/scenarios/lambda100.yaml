# Table 4, case 3: lambda_{i,1} = 100 on scenario 1, the value config/paper.yaml already has.
include: ../paper.yaml
