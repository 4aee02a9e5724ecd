"""Architecture rules, read from the source with ``ast`` (nothing here imports the project).

The modules are whatever ``.py`` files the folders in ``pyproject.toml``'s
``[tool.setuptools.package-dir]`` hold today (``modal/`` -> ``flapwing.modal``, ``rom/`` ->
``flapwing.rom``, ``meshes/`` -> ``flapwing.meshes``, subpackages included), so files can be
added and moved without touching this test.

* the intra-project import graph has no cycle; imports inside functions count, because a
  deferred import only hides a cycle until the function runs (``if TYPE_CHECKING:`` imports,
  which never run, do not; nor does the implicit import of a package's ``__init__`` before its
  submodule, or every package that re-exports its modules would be a cycle);
* every intra-project import names a module that exists (a moved module leaves deferred
  imports that only fail when their function is called);
* nothing imports the repository folders under their old top-level names (``import modal``,
  ``from rom...``, ``import meshes``): they only resolve when the checkout is the working
  directory;
* numba kernels take at most ``MAX_KERNEL_ARGS`` positional parameters.
"""

from __future__ import annotations

import ast
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROJECT = "flapwing"
MAX_KERNEL_ARGS = 8
NUMBA_DECORATORS = {"njit", "jit"}
# folders that are not the project's source: VCS, build output, caches, virtual environments
SKIP_DIRS = {".git", "build", "dist", "__pycache__", ".pytest_cache", ".mypy_cache", ".ruff_cache", ".tox", ".nox"}


def package_dirs(root: Path = ROOT) -> dict[str, Path]:
    """Import name -> folder, from ``[tool.setuptools.package-dir]`` in ``pyproject.toml``."""
    config = tomllib.loads((root / "pyproject.toml").read_text())
    mapping = config["tool"]["setuptools"]["package-dir"]
    return {package: root / folder for package, folder in mapping.items()}


def _source_files(folder: Path):
    for path in sorted(folder.rglob("*.py")):
        relative = path.relative_to(folder).parts
        if not any(part in SKIP_DIRS or part.startswith(".") for part in relative[:-1]):
            yield path


@dataclass(frozen=True)
class Module:
    name: str            # flapwing.rom.flight
    path: Path
    is_package: bool     # an __init__.py


def project_modules(root: Path = ROOT) -> dict[str, Module]:
    """Every module of the installed package, by dotted name (nested mappings win over their parents)."""
    modules: dict[str, Module] = {}
    claimed: set[Path] = set()
    for package, folder in sorted(package_dirs(root).items(), key=lambda kv: -len(kv[1].parts)):
        for path in _source_files(folder):
            if path in claimed:
                continue
            claimed.add(path)
            parts = list(path.relative_to(folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            name = ".".join([package, *parts[:-1]] if is_package else [package, *parts])
            modules[name] = Module(name, path, is_package)
    return modules


@dataclass(frozen=True)
class Import:
    """One imported name, as written (``target`` made absolute for relative imports)."""
    path: Path
    line: int
    target: str                 # module named by `import X` / the X of `from X import ...`
    name: str | None            # the imported name of `from X import name`, else None
    function: str | None        # enclosing function (qualified), None at module level
    type_checking: bool         # under `if TYPE_CHECKING:` (never runs)
    statement: str

    def where(self) -> str:
        scope = f", inside {self.function}()" if self.function else ""
        return f"{self.path.relative_to(ROOT) if self.path.is_relative_to(ROOT) else self.path}:{self.line}{scope}"


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _relative_base(module: str, is_package: bool, level: int) -> str | None:
    """The package a ``level``-dot relative import in ``module`` starts from; None if it leaves the project."""
    package = module.split(".") if is_package else module.split(".")[:-1]
    if level - 1 >= len(package):
        return None
    return ".".join(package[:len(package) - (level - 1)])


class _ImportCollector(ast.NodeVisitor):
    def __init__(self, path: Path, module: str | None, is_package: bool, source: str):
        self.path, self.module, self.is_package = path, module, is_package
        self.lines = source.splitlines()
        self.scope: list[tuple[str, bool]] = []        # (name, is_function)
        self.type_checking = 0
        self.imports: list[Import] = []
        self.errors: list[str] = []

    def _function(self) -> str | None:
        if not any(is_function for _, is_function in self.scope):
            return None
        return ".".join(name for name, _ in self.scope)

    def _statement(self, node) -> str:
        return self.lines[node.lineno - 1].strip() + (" ..." if node.end_lineno > node.lineno else "")

    def _add(self, node, target, name):
        self.imports.append(Import(self.path, node.lineno, target, name, self._function(), self.type_checking > 0,
                                   self._statement(node)))

    def _scoped(self, node, is_function):
        self.scope.append((node.name, is_function))
        self.generic_visit(node)
        self.scope.pop()

    def visit_FunctionDef(self, node):
        self._scoped(node, True)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_ClassDef(self, node):
        self._scoped(node, False)

    def visit_If(self, node):
        if _is_type_checking(node.test):
            self.type_checking += 1
            for child in node.body:
                self.visit(child)
            self.type_checking -= 1
            for child in node.orelse:
                self.visit(child)
        else:
            self.generic_visit(node)

    def visit_Import(self, node):
        for alias in node.names:
            self._add(node, alias.name, None)

    def visit_ImportFrom(self, node):
        if node.level:
            base = _relative_base(self.module, self.is_package, node.level) if self.module else None
            if base is None:
                self.errors.append(f"{self.path}:{node.lineno}: relative import leaves the project: "
                                   f"{self._statement(node)}")
                return
            target = f"{base}.{node.module}" if node.module else base
        else:
            target = node.module
        for alias in node.names:
            self._add(node, target, alias.name)


def collect_imports(path: Path, module: Module | None = None, source: str | None = None) -> tuple[list[Import], list[str]]:
    """All imports in one file, at any depth. ``module`` resolves relative imports."""
    source = path.read_text() if source is None else source
    tree = ast.parse(source, filename=str(path))
    collector = _ImportCollector(path, module.name if module else None, bool(module and module.is_package), source)
    collector.visit(tree)
    return collector.imports, collector.errors


@dataclass(frozen=True)
class Edge:
    importer: str
    imported: str
    imports: tuple[Import, ...]

    def describe(self) -> str:
        statements = dict.fromkeys(f"{i.where()}: {i.statement}" for i in self.imports)   # one per line
        return "; ".join(statements)


def resolve(imp: Import, modules: dict[str, Module]) -> str | None:
    """The project module an import loads: ``from P import m`` is the submodule P.m when there is one.

    Returns None for imports from outside the project; raises LookupError for a project import
    that names no existing module.
    """
    if imp.target != PROJECT and not imp.target.startswith(PROJECT + "."):
        return None
    if imp.name is not None and f"{imp.target}.{imp.name}" in modules:
        return f"{imp.target}.{imp.name}"
    if imp.target in modules:
        return imp.target
    if imp.target == PROJECT and imp.name is None:   # `import flapwing`: the namespace package itself
        return None
    raise LookupError(imp.target if imp.name is None or imp.target != PROJECT else f"{imp.target}.{imp.name}")


def import_graph(modules: dict[str, Module]) -> tuple[dict[str, dict[str, Edge]], list[str]]:
    """importer -> imported -> Edge over project modules (runtime imports only), and unresolved imports."""
    found: dict[tuple[str, str], list[Import]] = {}
    problems: list[str] = []
    for module in modules.values():
        imports, errors = collect_imports(module.path, module)
        problems += errors
        for imp in imports:
            try:
                target = resolve(imp, modules)
            except LookupError as exc:
                problems.append(f"{imp.where()}: `{imp.statement}` names no module {exc.args[0]!r} of the project")
                continue
            if target is not None and target != module.name and not imp.type_checking:
                found.setdefault((module.name, target), []).append(imp)
    graph: dict[str, dict[str, Edge]] = {name: {} for name in modules}
    for (a, b), imps in sorted(found.items()):
        graph[a][b] = Edge(a, b, tuple(imps))
    return graph, problems


def strongly_connected_components(graph: dict[str, dict[str, Edge]]) -> list[list[str]]:
    """Tarjan's algorithm (iterative); components in discovery order, nodes sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, successors = work[-1]
            for succ in successors:
                if succ not in index:
                    index[succ] = low[succ] = counter
                    counter += 1
                    stack.append(succ)
                    on_stack.add(succ)
                    work.append((succ, iter(sorted(graph[succ]))))
                    break
                if succ in on_stack:
                    low[node] = min(low[node], index[succ])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    components.append(sorted(component))
    return components


def shortest_cycle(graph: dict[str, dict[str, Edge]], component: list[str]) -> list[str]:
    """A shortest cycle through the component's first module, as [m0, m1, ..., m0]."""
    start, members = component[0], set(component)
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for succ in sorted(graph[node]):
                if succ == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if succ in members and succ not in previous:
                    previous[succ] = node
                    following.append(succ)
        frontier = following
    raise AssertionError(f"no cycle in component {component}")


def cycle_report(graph: dict[str, dict[str, Edge]]) -> list[str]:
    """One paragraph per import cycle: its modules, then each edge with file, line, scope."""
    reports = []
    for component in strongly_connected_components(graph):
        if len(component) < 2:
            continue
        cycle = shortest_cycle(graph, component)
        lines = [f"import cycle among {len(component)} modules {component}: " + " -> ".join(cycle)]
        for a, b in zip(cycle, cycle[1:]):
            lines.append(f"    {a} -> {b}: {graph[a][b].describe()}")
        reports.append("\n".join(lines))
    return reports


@dataclass(frozen=True, repr=False)
class Project:
    modules: dict[str, Module]
    graph: dict[str, dict[str, Edge]]
    problems: list[str]

    def __repr__(self) -> str:        # short, for pytest's failure reports
        return f"<{len(self.modules)} modules of {ROOT}>"


@pytest.fixture(scope="module")
def project() -> Project:
    modules = project_modules()
    return Project(modules, *import_graph(modules))


def test_the_module_graph_is_found(project):
    """The rules below are not vacuous: the mapping covers modal/ and rom/, with their imports."""
    modules, graph = project.modules, project.graph
    assert {f"{PROJECT}.modal", f"{PROJECT}.rom"} <= set(modules)
    assert any(m.startswith(f"{PROJECT}.rom.") for m in modules) and any(m.startswith(f"{PROJECT}.modal.") for m in modules)
    assert any(graph.values()), "no intra-project import found"


def test_no_import_cycles(project):
    reports = cycle_report(project.graph)
    assert not reports, "\n" + "\n".join(reports)


def test_project_imports_name_existing_modules(project):
    problems = project.problems
    assert not problems, "\n" + "\n".join(problems)


def _repository_python_sources(root: Path = ROOT):
    """(path, source) for every .py file of the checkout and every ```python block of its Markdown files."""
    def walk(folder: Path):
        for child in sorted(folder.iterdir()):
            if child.is_dir():
                if child.name in SKIP_DIRS or child.name.startswith(".") or child.name.endswith(".egg-info") \
                        or (child / "pyvenv.cfg").exists() or child.is_symlink():
                    continue
                yield from walk(child)
            else:
                yield child
    for path in walk(root):
        if path.suffix == ".py":
            yield path, path.read_text()
        elif path.suffix == ".md":
            text = path.read_text()
            for match in re.finditer(r"```python\n(.*?)```", text, flags=re.S):
                block = "\n" * text.count("\n", 0, match.start(1)) + match.group(1)   # keeps the file's line numbers
                try:
                    ast.parse(block)
                except SyntaxError:      # illustrative fragments
                    continue
                yield path, block


def old_top_level_imports(root: Path = ROOT) -> list[str]:
    old = {folder.name for folder in package_dirs(root).values()}        # modal, rom, meshes
    found = []
    for path, source in _repository_python_sources(root):
        imports, _ = collect_imports(path, source=source)
        for imp in imports:
            if imp.target.split(".")[0] in old:          # absolute only: relative targets start with flapwing
                found.append(f"{imp.where()}: {imp.statement}")
    return found


def test_nothing_imports_the_old_top_level_names():
    found = old_top_level_imports()
    assert not found, "import the installed names (flapwing.modal, flapwing.rom, flapwing.meshes):\n" + "\n".join(found)


def _numba_names(tree: ast.Module) -> set[str]:
    """Plain names bound to numba's decorators in one file (``from numba import njit as fast`` too)."""
    names = set(NUMBA_DECORATORS)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "numba":
            names |= {a.asname or a.name for a in node.names if a.name in NUMBA_DECORATORS}
    return names


def _is_numba_decorator(decorator: ast.expr, names: set[str]) -> bool:
    """``@njit``, ``@njit(...)``, ``@numba.njit``, ``@nb.jit(...)``, ..."""
    target = decorator.func if isinstance(decorator, ast.Call) else decorator
    return (isinstance(target, ast.Name) and target.id in names) or (
        isinstance(target, ast.Attribute) and target.attr in NUMBA_DECORATORS)


def _compiled_by_call(node: ast.Call, names: set[str]) -> str | None:
    """``f`` in ``njit(f)``, ``njit(cache=True)(f)``, ``numba.njit(...)(f)``: compiling without the decorator syntax."""
    if node.args and isinstance(node.args[0], ast.Name) and _is_numba_decorator(node.func, names):
        if isinstance(node.func, ast.Call) and (node.func.args and not isinstance(node.func.args[0], ast.Constant)):
            return None
        return node.args[0].id
    return None


def numba_kernels(path: Path, source: str | None = None) -> list[tuple[str, int, int | None]]:
    """(qualified name, line, positional parameter count or None for *args) of every numba-compiled function."""
    tree = ast.parse(path.read_text() if source is None else source, filename=str(path))
    names = _numba_names(tree)
    compiled_by_call = {f for node in ast.walk(tree) if isinstance(node, ast.Call)
                        if (f := _compiled_by_call(node, names))}
    kernels = []

    def visit(node, scope):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = ".".join([*scope, child.name])
                if not isinstance(child, ast.ClassDef) and (child.name in compiled_by_call or any(
                        _is_numba_decorator(d, names) for d in child.decorator_list)):
                    args = child.args
                    kernels.append((name, child.lineno,
                                    None if args.vararg else len(args.posonlyargs) + len(args.args)))
                visit(child, [*scope, child.name])
            else:
                visit(child, scope)

    visit(tree, [])
    return kernels


def test_numba_kernels_take_few_positional_parameters():
    """Long kernel signatures hide which array is which; group them into tuples or records."""
    too_long = []
    for module in project_modules().values():
        for name, line, count in numba_kernels(module.path):
            if count is None or count > MAX_KERNEL_ARGS:
                too_long.append(f"{module.path.relative_to(ROOT)}:{line} {module.name}.{name}: "
                                f"{'*args' if count is None else f'{count} positional parameters'}")
    assert not too_long, f"numba kernels with more than {MAX_KERNEL_ARGS} positional parameters:\n" + "\n".join(too_long)
