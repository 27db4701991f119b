format: aldmp-library/1
entries:
  - {primitive: p.yaml, query: [.nan]}
