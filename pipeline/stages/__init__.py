"""The stage layer: maps, loop search, cycle simulation and workspace tracking.

Each stage takes the model, a loop or a path, and its settings (:mod:`pipeline.settings`), and
returns a plain result object whose results.json fragment is
:func:`~pipeline.serialize.to_json` of it. Stages never
record anything.
"""
