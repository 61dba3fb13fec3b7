"""Module sizes and function lengths of the package (the "reads in one screen" rule).

Usage: ``python scripts/code_shape.py [--limit 80] [ROOT]``. Prints the largest modules, every
function longer than the limit (lines from ``def`` to its last line, decorators excluded), and a
last-line JSON summary.
"""

from __future__ import annotations

import argparse
import ast
import json
from pathlib import Path

PACKAGE_FOLDERS = ("pcsg_bench", "envs", "agents", "expert")


def scan(root: Path) -> tuple[list[tuple[int, str]], list[tuple[int, str]]]:
    """(lines, module) for every module and (lines, module:function) for every function."""
    modules, functions = [], []
    for folder in PACKAGE_FOLDERS:
        for path in sorted((root / folder).rglob("*.py")):
            text = path.read_text()
            rel = str(path.relative_to(root))
            modules.append((len(text.splitlines()), rel))
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    length = node.end_lineno - node.lineno + 1
                    functions.append((length, f"{rel}:{node.name}"))
    return modules, functions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", default=".", help="repository root")
    parser.add_argument("--limit", type=int, default=80, help="longest function [lines]")
    args = parser.parse_args()
    modules, functions = scan(Path(args.root))
    modules.sort(reverse=True)
    functions.sort(reverse=True)
    long = [f for f in functions if f[0] > args.limit]
    print("largest modules:")
    for n, name in modules[:8]:
        print(f"  {n:5d}  {name}")
    print(f"functions over {args.limit} lines:")
    for n, name in long:
        print(f"  {n:5d}  {name}")
    summary = {
        "modules": len(modules),
        "largest_module_lines": modules[0][0],
        "modules_over_600_lines": sum(n > 600 for n, _ in modules),
        "functions": len(functions),
        "functions_over_limit": len(long),
        "longest_function_lines": functions[0][0],
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
