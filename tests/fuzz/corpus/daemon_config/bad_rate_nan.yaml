primitives: [a.yaml]
rate: .nan
