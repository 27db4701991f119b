primitives: [a.yaml]
limits: {position_min: [1], position_max: [-1]}
