# Table 3, scenario 1: config/paper.yaml already flies it ([25, 11], [55, -6]).
include: ../paper.yaml
