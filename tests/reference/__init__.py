"""Independent scipy implementations of pamjoint's models, for tests and benchmarks only
(the package never imports them)."""
