primitives: [a.yaml]
limits: {position_min: [1],  [,2]}
