%YAML:1.0
---
names:
   - "01"
   - "02"
K_01: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1200.0, 0.0, 501.5, 0.0, 1201.0, 502.5, 0.0, 0.0, 1.0 ]
dist_01: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.1, 0.02, 0.0, 0.0, 0.003 ]
H_01: 1004
W_01: 1002
K_02: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800.0, 0.0, 319.5, 0.0, 800.0, 239.5, 0.0, 0.0, 1.0 ]
dist_02: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.0, 0.0, 0.0, 0.0, 0.0 ]
