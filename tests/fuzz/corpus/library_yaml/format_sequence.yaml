format: [a, b]
entries: {x: 1}
