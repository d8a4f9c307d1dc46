"""Verdicts: what ``psmc check``, the report's premise table and ``psmc tune`` conclude, in one place.

* `surface`: the error dynamics (11) per coordinate: M Hurwitz, the bounds, the scalar reaching and
  sampling conditions, the one-line verdict (`analyze`; the maths of M is `analysis.stability`'s);
* `plant_conditions`: a plant spec's conditions over its operating range (`evaluate_all`);
* `proved`: the same conditions proved by branch and bound on interval enclosures (`enclosures`):
  each "proved", "fails" (at a point) or "not proved" (`prove_all`; what ``psmc check --plant`` uses);
* `at_point`: the conditions' quantities at one point in floats (``psmc check --at``);
* `premises`: the premises those conditions rest on, verified on one run of the spec's loop;
* `gains`: the gains in effect (`effective_gains`: declared defaults, the spec's, the flags);
* `overall`: the overall verdict line of ``psmc check`` (`overall`).
"""
