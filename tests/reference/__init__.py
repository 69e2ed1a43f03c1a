"""Test oracles: the equations written out plainly, for the fast code to be checked against.

``afvnn``: AFVNN + AVCDM cell by cell (:class:`~reference.afvnn.ReferenceModel`);
``lgmd``: the LGMD baseline as first implemented; ``as_written``: single
equations of the retina, lamina and medulla in their printed form. Nothing
under ``afvnn_cli/`` imports them; ``benchmarks/bench.py`` times the first.
"""
