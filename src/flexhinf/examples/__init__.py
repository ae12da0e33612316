"""Worked examples with closed-form solutions, used as references by the analysis tools,
the reproduction and the tests.

* :mod:`flexhinf.examples.scalar`: the scalar example of thesis 4.5 (van der Schaft's
  example), x' = u + atan(x) w, whose HJI equation is solved exactly (Ch. 4).
"""
