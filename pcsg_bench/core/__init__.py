"""The lowest layer: types every other layer shares (criteria events, route statuses, infraction
keys), the benchmark version and atomic file writing. Imports nothing else of pcsg-bench."""
