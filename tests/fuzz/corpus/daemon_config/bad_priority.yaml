primitives: [a.yaml]
realtime: {priority: 1000}
