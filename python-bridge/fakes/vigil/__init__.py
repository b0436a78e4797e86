"""A FAKE of VIGIL's package, for praxis's tests (see python-bridge/fakes/README.md): the modules praxis's
``--protocol vigil`` imports, at the real paths with the real signatures (VIGIL a68cc89), each text a placeholder
that names the arguments it was built from. No simulator, no model, none of VIGIL's wording."""
