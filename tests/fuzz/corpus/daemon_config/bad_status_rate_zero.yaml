primitives: [a.yaml]
status_rate: 0
