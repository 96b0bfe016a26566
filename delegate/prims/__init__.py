"""GPU prims (Hydra's rprims): GL buffers for a snapshot's meshes, ``sync(data, dirty,
param)`` and ``finalize(param)``, their shadow proxies and the merged meshes of crowds."""
