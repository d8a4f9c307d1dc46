"""Designing a robot's spec for ``psmc plant import``: the import's operating set on the reference's
tube and its stated uncertainty (`tube_bounds`), its default gains (`gain_rule`) and the spec's data
and TOML (`spec_writer`). Above `robots` (the chain's dynamics) and `plants` (the tube): nothing
below imports it."""
