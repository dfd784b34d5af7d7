"""Measured dynamics in (docs/measured.md): tap-test frequency response functions read from
their files (:mod:`clampopt.frf.formats`, one reader a format), converted to receptance
(:mod:`clampopt.frf.data`), fitted with modal parameters (:mod:`clampopt.frf.fit`: LSCF
poles from sdypy-EMA, a stabilisation chart, real modal masses by least squares), and
synthetic measurements of known modes for the examples and tests
(:mod:`clampopt.frf.synthetic`)."""
