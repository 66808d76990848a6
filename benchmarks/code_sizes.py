"""Sizes of a tree: its largest modules, classes and functions (lines), by AST.

    python benchmarks/code_sizes.py [TREE]     (default: this checkout)
"""
import ast
import pathlib
import sys

tree = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parents[1]
root = tree / "segman_ros"
sizes: dict[str, list[tuple[int, str]]] = {"module": [], "class": [], "function": []}
for path in root.rglob("*.py"):
    text = path.read_text()
    rel = path.relative_to(tree)
    sizes["module"].append((len(text.splitlines()), str(rel)))
    for node in ast.walk(ast.parse(text)):
        kind = ("class" if isinstance(node, ast.ClassDef) else
                "function" if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) else None)
        if kind:
            sizes[kind].append((node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
for kind, found in sizes.items():
    largest = ", ".join(f"{name} {n}" for n, name in sorted(found, reverse=True)[:3])
    print(f"largest {'classes' if kind == 'class' else kind + 's'}: {largest}")
