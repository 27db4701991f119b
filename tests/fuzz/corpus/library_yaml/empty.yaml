format: aldmp-library/1
entries: []
