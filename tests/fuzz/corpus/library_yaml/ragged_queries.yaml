format: aldmp-library/1
entries:
  - {primitive: p.yaml, query: [1, 2]}
  - {primitive: p.yaml, query: [1]}
