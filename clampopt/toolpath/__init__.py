"""Tool-path sources (docs/model.md Sections 9.5 and 9.6).

A pass reaches the model as :class:`clampopt.toolpath.source.PassSamples`: the sampled tool
positions with, at each, the mass properties of the in-process workpiece, the pass frame
(feed direction, spindle sense) and the cutter's engagement. Two sources make them:

* the built-in stripe generator (:class:`clampopt.model.geometry.ToolPath`, sampled by
  :mod:`clampopt.toolpath.stripes`, which also writes it as G-code);
* a G-code program (:mod:`clampopt.toolpath.gcode` reads it,
  :mod:`clampopt.toolpath.zmap` keeps the in-process workpiece,
  :mod:`clampopt.toolpath.engagement` finds the immersion, :mod:`clampopt.toolpath.passes`
  splits it into passes).

Statics, response, checks, optimisation and certification read ``PassSamples`` only.
"""
