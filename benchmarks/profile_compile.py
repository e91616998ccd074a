"""Where a first call's compile time goes: each compiled function's own share.

    python benchmarks/profile_compile.py [--top N]

A fresh process with an empty numba cache makes the paper's first limit cycle; numba's
compile events give each function's wall time, the time of the functions it compiled
inside subtracted (its own share: its typing, lowering and the optimisation of its
module, which links and optimises again everything it calls). Printed: the total, the
largest shares, their sum and how many functions were compiled. A diagnostic, not a
benchmark of record (nothing is saved).
"""

import sys
import tempfile

from _common import fresh_process, machine

_PROFILE = """
import collections, json, time
from numba.core import event
stack, own = [], collections.Counter()
class Listener(event.Listener):
    def on_start(self, e):
        f = e.data["dispatcher"].py_func
        stack.append([f"{f.__module__.split('.')[-1]}.{f.__qualname__}", time.perf_counter(), 0.0])
    def on_end(self, e):
        name, start, inner = stack.pop()
        spent = time.perf_counter() - start
        own[name] += spent - inner
        if stack:
            stack[-1][2] += spent
event.register("numba:compile", Listener())
import pamjoint as pj
s = time.perf_counter()
pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
print(json.dumps({"seconds": time.perf_counter() - s, "own": own.most_common()}))
"""


def main(top: int = 20) -> None:
    with tempfile.TemporaryDirectory() as cache:
        res = fresh_process(_PROFILE, cache)
    print(f"first limit cycle, empty cache: {res['seconds']:.1f} s on {machine()}")
    for name, seconds in res["own"][:top]:
        print(f"  {seconds:6.2f} s  {name}")
    total = sum(s for _, s in res["own"])
    print(f"  {total:6.2f} s  in all, {len(res['own'])} functions compiled")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[args.index("--top") + 1]) if "--top" in args else 20)
