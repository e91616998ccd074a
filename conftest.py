"""pytest's settings for the sources (``--doctest-modules src/pamjoint``): the kernels'
template modules are loaded by the registry with a plant bound, never as themselves."""

collect_ignore_glob = ["src/pamjoint/_numerics/engine/[!_]*.py"]
