"""A FAKE of EmbodiedBench's package, for praxis's tests (see python-bridge/fakes/README.md). No simulator runs."""
