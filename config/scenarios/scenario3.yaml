# Table 3, scenario 3 (read from the garbled table as [25, -13], [55, 23]).
include: ../paper.yaml
obstacles: [[25, -13], [55, 23]]
