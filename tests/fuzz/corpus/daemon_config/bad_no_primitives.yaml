rate: 1000
