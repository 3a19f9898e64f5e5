"""The installed Python module imports from the prefix and runs the default scenario."""
import fjtune

r = fjtune.simulate()
assert r.status == "ok", r.status
assert len(r.trajectory["t"]) == r.samples > 0
print(fjtune.__file__, r.samples, "samples")
