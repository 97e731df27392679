"""Mutation check: plant a known bug in a copy of HEAD and see a default test fail.

Each mutation below is a mistake a refactoring of the tabular rules could make (a wrong power of
gamma in the Eq. 4 backup, an identity shuffle, an off-by-one in a window, a bootstrap from a
terminal state, a softmax that ignores beta, a kernel that never reshuffles, swapped priority
rules). For each, the tool checks out HEAD into a temporary worktree, applies the one-line
change, runs the listed default tests (``-m "not slow"``, stopping at the first failure) and
reports whether some test failed, as it must.

Usage: ``python tools/mutation_check.py [NAME ...]`` (all mutations without arguments).
Takes a few minutes per mutation (each worktree compiles its own numba cache).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    """One planted bug: replace ``old`` by ``new`` in ``path``; ``tests`` must then fail."""

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


MUTATIONS = (
    Mutation("gamma-power-eq4-term", "src/neurorl/rules/scalar.py",
             "return probability * (reward + gamma * v_next)",
             "return probability * (reward + gamma * gamma * v_next)",
             ("tests/rules/test_scalar_rules.py", "tests/experiments/test_massi2022_tmaze.py")),
    Mutation("gamma-power-expert-vi", "src/neurorl/agents/experts.py",
             "delta[k] = reward[k] + gamma * expected_value - q[s, a]",
             "delta[k] = reward[k] + gamma * gamma * expected_value - q[s, a]",
             ("tests/agents/test_experts.py",)),
    Mutation("identity-shuffle", "src/neurorl/rules/scalar.py",
             "j = min(int(rng.random() * (i + 1)), i)",
             "j = min(int(rng.random() * (i + 1)), i) * 0 + i",
             ("tests/rules/test_scalar_rules.py",
              "tests/experiments/test_massi2022_kernel_equivalence.py")),
    Mutation("fig5-window-off-by-one", "src/neurorl/analysis/massi2022_replay.py",
             "(switch_trial - tail, switch_trial),", "(switch_trial - tail + 1, switch_trial),",
             ("tests/analysis", "tests/claims")),
    Mutation("mb-expert-window-off-by-one", "src/neurorl/agents/experts.py",
             "deque(maxlen=self.config.window)", "deque(maxlen=self.config.window + 1)",
             ("tests/agents/test_experts.py",)),
    Mutation("terminal-bootstraps", "src/neurorl/rules/scalar.py",
             "target = reward if terminal else reward + gamma * v_next",
             "target = reward + gamma * v_next",
             ("tests/rules/test_scalar_rules.py", "tests/replay")),
    Mutation("softmax-ignores-beta", "src/neurorl/rules/scalar.py",
             "weights[a] = np.exp(beta * q_row[a] - top)", "weights[a] = np.exp(q_row[a] - top)",
             ("tests/rules/test_scalar_rules.py", "tests/experiments/test_massi2022_tmaze.py")),
    Mutation("kernel-never-reshuffles", "src/neurorl/replay/compiled.py",
             "if shuffled and params.reshuffle_each_pass and passes > 0:", "if False:",
             ("tests/experiments/test_massi2022_kernel_equivalence.py",)),
    Mutation("kernel-priority-rule-swapped", "src/neurorl/replay/compiled.py",
             "priority = popped_priority * model[s, a, x] if params.priority_arrival else error",
             "priority = error if params.priority_arrival else popped_priority * model[s, a, x]",
             ("tests/experiments/test_massi2022_kernel_equivalence.py",)),
)  # fmt: skip


def check(mutation: Mutation) -> tuple[bool, str]:
    """Apply ``mutation`` to a worktree of HEAD and run its tests; ``(caught, summary)``."""
    with tempfile.TemporaryDirectory(prefix=f"mutation-{mutation.name}-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(tree),
                        "HEAD"], check=True)  # fmt: skip
        try:
            target = tree / mutation.path
            source = target.read_text()
            if mutation.old not in source:
                raise SystemExit(f"{mutation.name}: {mutation.old!r} not found in {mutation.path}")
            target.write_text(source.replace(mutation.old, mutation.new, 1))
            env = dict(os.environ, PYTHONPATH=str(tree / "src"), PYTHONHASHSEED="0",
                       NUMBA_CACHE_DIR=str(tree / ".numba-cache"))  # fmt: skip
            result = subprocess.run(
                [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-n", "0",
                 "-m", "not slow", *mutation.tests],
                cwd=tree, env=env, capture_output=True, text=True, check=False,
            )  # fmt: skip
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                           check=False)  # fmt: skip
    lines = [line for line in result.stdout.splitlines() if line.startswith("FAILED")]
    tail = result.stdout.strip().splitlines()[-1:] or ["(no output)"]
    return result.returncode == 1 and bool(lines), "; ".join(lines[:1] + tail)


def main() -> None:
    """Run the chosen mutations; exit 1 if a default test missed one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="mutations to run (default: all)")
    args = parser.parse_args()
    known = {m.name: m for m in MUTATIONS}
    unknown = [n for n in args.names if n not in known]
    if unknown:
        parser.error(f"unknown mutations {unknown}; known: {sorted(known)}")
    missed = 0
    for mutation in [known[n] for n in args.names] or list(MUTATIONS):
        caught, summary = check(mutation)
        missed += not caught
        print(f"{'caught' if caught else 'MISSED'} {mutation.name}: {summary}", flush=True)
    raise SystemExit(1 if missed else 0)


if __name__ == "__main__":
    main()
