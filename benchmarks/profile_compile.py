"""Where a first call's compile time goes: each compiled function's own share.

    python benchmarks/profile_compile.py [--top N]

A fresh process with an empty numba cache makes the paper's first limit cycle; numba's
compile events give each function's wall time, the time of the functions it compiled
inside subtracted (its own share: its typing, lowering and the optimisation of its
module, which links and optimises again everything it calls). Printed: the total, the
largest shares, their sum and how many functions were compiled; then the size of each
compiled function's module (LLVM instructions after optimisation, its callees' code
linked in) beside the code all modules hold without repeats, which is how much more
LLVM optimises and emits than it would with each function's code in one module only;
and the compile by stage: numba's lowering to LLVM IR, LLVM's passes and machine code,
and the rest (typing above all), which no setting of LLVM's shortens.
A diagnostic, not a benchmark of record (nothing is saved).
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
from numba.core import codegen, lowering
stages, inside = collections.Counter(), []  # a stage's time less the stages it ran
def timed(cls, name, stage):
    orig = getattr(cls, name)
    def f(*a, **k):
        inside.append(0.0)
        start = time.perf_counter()
        try:
            return orig(*a, **k)
        finally:
            spent = time.perf_counter() - start
            stages[stage] += spent - inside.pop()
            if inside:
                inside[-1] += spent
    setattr(cls, name, f)
timed(lowering.Lower, "lower", "lowering (numba IR to LLVM IR, in Python)")
timed(codegen.CPUCodeLibrary, "add_ir_module", "LLVM: parse, function passes")
timed(codegen.CPUCodeLibrary, "_optimize_final_module", "LLVM: module passes (O3)")
timed(codegen.CPUCodeLibrary, "_finalize_final_module", "LLVM: machine code")
import pamjoint as pj
s = time.perf_counter()
pj.find_limit_cycle(pj.Pulse(1.5e5, 0.4e5, 0.1))
seconds = time.perf_counter() - s
import sys
from numba.core.registry import CPUDispatcher
sizes, distinct, seen = {}, {}, set()
for mod in list(sys.modules.values()):
    for name, f in list(vars(mod).items()) if mod.__name__.startswith("pamjoint") else ():
        if isinstance(f, CPUDispatcher) and id(f) not in seen:
            seen.add(id(f))
            for cres in f.overloads.values():
                counts = {fn.name: sum(len(list(b.instructions)) for b in fn.blocks)
                          for fn in cres.library._final_module.functions if not fn.is_declaration}
                sizes[f"{mod.__name__.split('.')[-1]}.{name}"] = sum(counts.values())
                distinct.update(counts)
print(json.dumps({"seconds": seconds, "own": own.most_common(), "sizes": sizes,
                  "distinct": sum(distinct.values()), "stages": stages.most_common()}))
"""


def main(top: int = 20) -> None:
    with tempfile.TemporaryDirectory() as cache:
        res = fresh_process(_PROFILE, cache)
    print(f"first limit cycle, empty cache: {res['seconds']:.1f} s on {machine()}")
    for name, seconds in res["own"][:top]:
        print(f"  {seconds:6.2f} s  {name}")
    total = sum(s for _, s in res["own"])
    print(f"  {total:6.2f} s  in all, {len(res['own'])} functions compiled")
    print("by stage (the functions' compiles together):")
    for stage, seconds in res["stages"]:
        print(f"  {seconds:6.2f} s  {stage}")
    rest = total - sum(s for _, s in res["stages"])
    print(f"  {rest:6.2f} s  typing and numba's other passes (the rest)")
    sizes = sorted(res["sizes"].items(), key=lambda kv: -kv[1])
    print("LLVM instructions in each compiled function's module (its callees linked in):")
    for name, n in sizes[:top]:
        print(f"  {n:7d}  {name}")
    emitted = sum(n for _, n in sizes)
    print(f"  {emitted:7d}  in all {len(sizes)} modules; {res['distinct']} without repeats "
          f"({emitted / res['distinct']:.1f} times)")  # fmt: skip


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[args.index("--top") + 1]) if "--top" in args else 20)
