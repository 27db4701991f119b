format: aldmp-library/1
entries:
  - {primitive: [p.yaml], query: [1]}
  - {primitive: p.yaml, query: {a: 1}}
