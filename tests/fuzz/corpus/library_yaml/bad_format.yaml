format: aldmp-library/2
