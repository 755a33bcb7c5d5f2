openapi: 3.1.0
info:
  title: Clausal
  version: 0.1.0
  description: Train and serve interpretable reinforcement-learning agents built on Regression Tsetlin Machines.
paths: {}
