"""The translucency model's home (GL-free): which light crosses each translucent prim, how,
and what is cached for it. ``tiers.py`` the tiers, cheapest first; ``terms.py`` the
per-light GLSL terms; ``plan.py`` one prim's plan; ``planner.py`` a Renderer's plans.
The Renderer asks the planner what to run; the passes (``delegate/passes``) stay passes.
"""
