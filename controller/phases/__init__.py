"""The cycle's phases, one module each; wiring only (the algorithms live in perception/ and planning/)."""
