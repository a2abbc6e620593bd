# Table 3, scenario 4 (read from the garbled table as [20, -23], [50, 17]).
include: ../paper.yaml
obstacles: [[20, -23], [50, 17]]
