"""The translucency model's home: which light crosses each translucent prim, how, and what
is cached for it.

* ``tiers.py``  — the tiers, cheapest first (one registry entry + its shader include each):
  ``opaque`` (the medium's surface only), ``transmission`` (the local slab term, no extra
  pass), ``walk`` (the translucent-shadow-map glow gathered per sample; the seed's SH
  accumulation for local lights, at the plan's cube size and proxy), ``vertex`` (the glow
  gathered at the vertices with its bounce: the most accurate mode).
* ``terms.py``  — the per-light GLSL terms the forward pass can compile in.
* ``plan.py``   — what a prim needs, from what the scene says (GL-free): its optical size,
  thickness distribution, pixels on screen and lights → the cheapest tier whose estimated
  error stays within ``errorBudget``, with hysteresis.
* ``planner.py`` — the per-prim plans of a Renderer, cached with the prim's versions and
  re-decided only when an input moved.

The Renderer asks the planner what to run; the passes (``delegate/passes``) stay passes.
"""
