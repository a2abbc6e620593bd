# Table 3, scenario 2 (the table is garbled in the text; read as [20, -7], [50, 11]).
include: ../paper.yaml
obstacles: [[20, -7], [50, 11]]
