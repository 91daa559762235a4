"""The bottom layer, under the models: user errors (one line per problem), atomic outputs,
the validating loader of every input file and run budgets. It imports nothing of ours, so
``statespaces``, ``primitives`` and ``ompl_mamp`` may all use it (docs/design.md, "Layers")."""
