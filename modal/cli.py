"""The modal stage's commands of ``flapwing``: ``mesh`` and ``modes`` (the parser is :mod:`rom.cli`).

Every command validates its input (and its outputs: an existing file is refused unless
``--overwrite``) before any long computation and exits with status 2 and a one-line
``flapwing: error: ...`` message on bad input. With ``--json`` a command prints exactly one JSON
object on stdout; logs go to stderr. The output helpers here (:func:`output_folder`,
:func:`staged_files`) serve ``fly`` and ``run`` too.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import logging
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

log = logging.getLogger("flapwing")


def _number(text: str, positive: bool) -> float:
    what = "a positive finite number" if positive else "a finite number"
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not np.isfinite(v) or (positive and v <= 0):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def positive(text: str) -> float:
    return _number(text, positive=True)


def finite(text: str) -> float:
    return _number(text, positive=False)


def four_numbers(names: str):
    """argparse type: four comma-separated finite numbers (``names`` like ``"E1,E2,G12,NU12"``) as a tuple."""
    def parse(text: str) -> tuple[float, ...]:
        parts = text.split(",")
        try:
            values = tuple(float(x) for x in parts)
        except ValueError:
            values = ()
        if len(values) != 4 or not all(np.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"expected four comma-separated finite numbers {names}, got {text!r}")
        return values

    return parse


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


# ------------------------------------------------------------------------------------------ output files
# Results are never mixed or misleading: an existing output is refused unless --overwrite is given,
# and every output is written under a temporary name next to its target (same file system) and moved
# into place only once complete, so a failure leaves nothing behind and does not touch the target.

def add_overwrite_option(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--overwrite", action="store_true",
                   help=f"replace an existing {what} (default: refuse to write over it)")


class OutputError(OSError):
    """An OS error while writing an output, said for the user: what failed, at the user's path (never a
    temporary name), and what to do. ``str()`` is that one line; ``errno`` and ``filename`` as the
    original error's, ``filename`` the user's path."""

    def __str__(self) -> str:
        return self.strerror


#: What to do, by errno, after an OS error while writing an output.
_ADVICE = {
    errno.ENOSPC: "free some space there, or write elsewhere",
    errno.EDQUOT: "free some of your quota, or write elsewhere",
    errno.EFBIG: "write to another file system",
    errno.EROFS: "the file system is read-only: write elsewhere",
    errno.EACCES: "no permission to write there: write elsewhere",
    errno.EPERM: "no permission to write there: write elsewhere",
    errno.ENAMETOOLONG: "give a shorter path",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
}
#: Errors of writing that name no file (a write() on a full disk): they are given the output's path.
_UNNAMED_WRITE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO}


def output_error(exc: OSError, renames: dict[Path, Path], fallback: Path | None = None) -> OSError:
    """``exc`` said for the user when it is an error of writing an output: its file named by the
    user's path (``renames``: temporary file or folder -> its final path; a file inside a temporary
    folder keeps its place inside it), or ``fallback`` for a write error that names no file. Other
    errors (an input that cannot be read) come back unchanged."""
    name = exc.filename
    target = None
    if name is None:
        target = fallback if exc.errno in _UNNAMED_WRITE_ERRORS else None
    else:
        path = Path(os.fsdecode(name))
        for tmp, final in renames.items():
            if path == tmp or tmp in path.parents:
                target = final / path.relative_to(tmp)
                break
    if target is None or isinstance(exc, OutputError):
        return exc
    what = (exc.strerror or type(exc).__name__).rstrip(".")
    what = what[:1].lower() + what[1:]
    advice = _ADVICE.get(exc.errno)
    return OutputError(exc.errno, f"{what} while writing {target}" + (f": {advice}" if advice else ""), str(target))


@contextlib.contextmanager
def writing(path):
    """Give an OSError of the block that names no file (a full disk's write error) the file ``path``."""
    try:
        yield
    except OSError as exc:
        if exc.filename is None and exc.errno in _UNNAMED_WRITE_ERRORS:
            exc.filename = str(path)
        raise


def check_writable_place(path: str, option: str, kind: str = "file") -> None:
    """Refuse, before any computation, an output ``path`` (of ``option``) that cannot be written: a
    part of its path that is a file, a folder that is read-only or not ours to write, a mount point.
    ``kind``: "file" (written next to it, then renamed), "folder" (the same, so a mount point, which
    cannot be renamed, is refused), "inside" (a folder whose files are written in it: a sweep's)."""
    p = Path(path)
    if kind == "folder" and p.is_dir() and os.path.ismount(p):
        raise ValueError(f"{option} {path!r} is a mount point, which cannot be replaced; give a folder inside it "
                         f"(e.g. {str(p / 'run')!r})")
    ancestor = p.absolute() if kind == "inside" else p.absolute().parent
    while not ancestor.exists() and not ancestor.is_symlink() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{option} {path!r}: {str(ancestor)!r} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        why = "is on a read-only file system" if _read_only(ancestor) else "is not writable by you"
        raise ValueError(f"{option} {path!r}: the folder {str(ancestor)!r} {why}; write elsewhere")


def _read_only(folder: Path) -> bool:
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        return False


def check_new_file(path: str, overwrite: bool, option: str) -> Path:
    """The output file ``path`` of ``option``: refused if it is a folder, exists and not ``overwrite``,
    or cannot be written there (:func:`check_writable_place`)."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{option} {path!r} is a folder; give a file name")
    if (p.exists() or p.is_symlink()) and not overwrite:
        raise ValueError(f"{option} {path!r} exists; give --overwrite to replace it")
    check_writable_place(path, option)
    return p


@contextlib.contextmanager
def staged_files(targets: dict[str, Path]):
    """Yield temporary paths (same suffix) next to each target; move them all into place when the block
    succeeds, delete them when it fails."""
    temps: dict[str, Path] = {}
    try:
        for key, target in targets.items():
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp" + target.suffix, dir=target.parent)
            os.close(fd)
            temps[key] = Path(tmp)
        yield {key: str(tmp) for key, tmp in temps.items()}
        for key, target in targets.items():
            os.replace(temps[key], target)
    except OSError as exc:  # named by the user's file, not the temporary one
        renames = {tmp: targets[key] for key, tmp in temps.items()}
        raise output_error(exc, renames, next(iter(targets.values()), None) if len(targets) == 1 else None) from None
    finally:
        for tmp in temps.values():
            tmp.unlink(missing_ok=True)


def check_output_folder(path: str, overwrite: bool) -> Path:
    """The output folder ``path`` (``-o``): refused if it is a file, holds the current folder, or is a
    non-empty folder and not ``overwrite``."""
    out = Path(path)
    if (out.exists() or out.is_symlink()) and not out.is_dir():
        raise ValueError(f"-o {path!r} exists and is not a folder")
    here, resolved = Path.cwd().resolve(), out.resolve()
    if resolved == here or resolved in here.parents:
        raise ValueError(f"-o {path!r} is the current folder or holds it; give a new folder name")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise ValueError(f"output folder {path!r} exists and is not empty; give --overwrite to replace it "
                         "(the whole folder)")
    check_writable_place(path, "-o", "folder")
    return out


def refuse_inputs_inside(out: Path, **inputs) -> None:
    """With --overwrite the old folder goes: refuse when an input file (option -> path) lies in it."""
    if not out.is_dir():
        return
    root = out.resolve()
    for option, path in inputs.items():
        if path is not None and root in Path(path).resolve().parents:
            raise ValueError(f"{option} {str(path)!r} lies in the output folder {str(out)!r}, which --overwrite "
                             "would replace; choose another -o")


@contextlib.contextmanager
def output_folder(path: str, overwrite: bool):
    """Yield a temporary folder next to ``path``; when the block succeeds it becomes ``path`` (an old
    folder there is replaced whole, with ``overwrite``); when it fails it is deleted and ``path`` is
    untouched."""
    out = check_output_folder(path, overwrite)
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=parent))
    except OSError as exc:  # whatever it names (the temporary folder) stands for the output folder
        raise output_error(exc, {Path(os.fsdecode(exc.filename)): out} if exc.filename else {}, out) from None
    try:
        yield stage
        check_output_folder(path, overwrite)  # again: something may have been written there meanwhile
        target = parent / out.name
        old = None
        if target.is_dir() and not target.is_symlink() and not any(target.iterdir()):
            target.rmdir()
        elif target.exists() or target.is_symlink():
            old = stage.with_name(stage.name + ".old")
            os.rename(target, old)
        try:
            os.rename(stage, target)
        except OSError:
            if old is not None:
                os.rename(old, target)
            raise
        if old is not None:
            old.unlink() if old.is_symlink() else shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:  # named by the user's path, not the temporary folder's
        raise output_error(exc, {stage: out}, out) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _default_size(outline) -> float:
    """Mean chord / 5 [m]: converged frequencies to < 0.05 % with Argyris (VALIDATION.md)."""
    from .planforms import default_element_size

    return default_element_size(outline)


def _cmd_mesh(args) -> dict:
    from .meshing import MeshingError, mesh_file_format, mesh_planform
    from .outline import rectangle_outline
    from .outline_io import read_outline

    out = check_new_file(args.output, args.overwrite, "-o")
    size = args.size
    if args.kind == "rectangle" and args.aspect_ratio is None and args.r2 is None and args.taper is None:
        if args.span is None or args.chord is None:
            raise ValueError("mesh rectangle needs --span and --chord [m]")
        outline, source = rectangle_outline(args.span, args.chord), "the rectangle"
    elif args.kind in _NEEDS:
        if args.points is not None:
            raise ValueError(f"mesh {args.kind} takes no POINTS file, only {_NEEDS[args.kind]}")
        planform = _planform(args)
        outline, source = planform.outline(), f"the {args.kind} planform"
        size = size if size is not None else 0.2 * planform.mean_chord  # as a sweep meshes it
    else:
        given = [f"--{n.replace('_', '-')}" for n in ("aspect_ratio", "r2", "taper") if getattr(args, n) is not None]
        if given:
            raise ValueError(f"mesh outline takes no {', '.join(given)} (the outline file gives the shape)")
        if args.points is None:
            raise ValueError("mesh outline needs a POINTS file (CSV or JSON of (x, y) in metres)")
        outline, source = read_outline(args.points), repr(args.points)
    size = size if size is not None else _default_size(outline)
    mesh_file_format(out)  # an unknown extension is refused before meshing (and before making folders)
    out.resolve().parent.mkdir(parents=True, exist_ok=True)
    try:
        mesh = mesh_planform(outline, size, out)
    except MeshingError as exc:
        raise MeshingError(f"{source}: {exc}") from None
    n_tri = sum(len(b.data) for b in mesh.cells if b.type == "triangle")
    summary = {"file": str(args.output), "n_nodes": int(len(mesh.points)), "n_triangles": int(n_tri),
               "element_size_m": size, "area_m2": outline.area}
    if outline.veins:  # each embedded in the mesh as the line group named after it
        from .mesh_io import vein_edge_groups

        groups = vein_edge_groups(mesh)
        summary["veins"] = [{"name": v.name, "length_m": v.length, "n_edges": int(len(groups[v.name]))}
                            for v in outline.veins]
    return summary


_NEEDS = {"rectangle": "--span and --chord or --aspect-ratio", "tapered": "--span, --chord (the root chord) or "
          "--aspect-ratio, and --taper", "ellington": "--span, --aspect-ratio and --r2"}


def _planform(args):
    """The parametric planform of ``flapwing mesh rectangle|tapered|ellington`` (one-line errors)."""
    from .planforms import ParametricPlanform

    if args.span is None:
        raise ValueError(f"mesh {args.kind} needs {_NEEDS[args.kind]}")
    try:
        return ParametricPlanform(args.kind, args.span, chord=args.chord, aspect_ratio=args.aspect_ratio,
                                  r2=args.r2, taper=args.taper)
    except (TypeError, ValueError) as exc:
        name, _, rest = str(exc).partition(" must ")
        text = f"--{name.replace('_', '-')} must {rest}" if rest and " " not in name else str(exc)
        raise ValueError(f"mesh {args.kind}: {text}") from None


def _read_field(path: str | None, where: str, name: str):
    from .material import ElementField, NodalField

    if path is None:
        return None
    values = _read_values(path, name)
    cls = NodalField if where == "node" else ElementField
    try:
        return cls(np.asarray(values).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"the {name} field {path!r}: {exc}") from None


def _read_angle_field(path: str):
    """``--principal-angle-field``: one angle per triangle [deg] -> :class:`ElementAngleField` [rad]."""
    from .material import ElementAngleField

    values = _read_values(path, "principal angle")
    try:
        degrees = ElementAngleField(np.asarray(values).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"the principal angle field {path!r}: {exc}") from None
    return ElementAngleField(np.deg2rad(degrees.values))


def _read_values(path: str, name: str) -> np.ndarray:
    """The numbers in a field file (.npy, or text/CSV), or ValueError naming the file."""
    npy = path.endswith(".npy")
    if os.path.isdir(path):
        raise ValueError(f"cannot read the {name} field {path!r}: it is a folder")
    try:
        values = np.load(path, allow_pickle=False) if npy else np.loadtxt(path, delimiter=",", ndmin=1)
    except FileNotFoundError:
        raise ValueError(f"cannot read the {name} field {path!r}: file not found") from None
    except OSError as exc:
        raise ValueError(f"cannot read the {name} field {path!r}: {exc.strerror or type(exc).__name__}") from None
    except MemoryError:
        raise ValueError(f"cannot read the {name} field {path!r}: it is larger than the memory") from None
    except (ValueError, UnicodeDecodeError, EOFError):  # numpy's own text quotes the file: not repeated
        what = "a .npy array" if npy else "text with one number per line (or per comma-separated entry)"
        raise ValueError(f"cannot read the {name} field {path!r}: not {what}") from None
    return values


def modal_model(args):
    """Read the mesh and material from ``args``, then solve (all checks first)."""
    from . import plate_modes

    material = material_from_args(args)
    veins = veins_from_args(args)
    return plate_modes(mesh_from_args(args), material, n_modes=args.modes, element=args.element,
                       max_memory_gb=getattr(args, "max_memory_gb", 4.0), veins=veins)


def veins_from_args(args) -> tuple:
    """The veins of ``--veins FILE`` (:func:`modal.veins.read_veins`), or none."""
    from .veins import read_veins

    path = getattr(args, "veins", None)
    return () if path is None else read_veins(path)


def mesh_from_args(args):
    """The checked mesh of ``args.mesh`` with the clamp of ``--leading-edge`` or ``--clamp-segment``."""
    from . import read_mesh

    if args.clamp_segment is not None:
        x0, y0, x1, y1 = args.clamp_segment
        leading_edge = ((x0, y0), (x1, y1))
    else:
        leading_edge = args.leading_edge
    return read_mesh(args.mesh, leading_edge=leading_edge)


def material_from_args(args):
    """The plate material of the options (isotropic ``--modulus``, or ``--orthotropic`` /
    ``--bending-stiffness`` with ``--principal-angle-deg`` or ``--principal-angle-field``)."""
    from . import OrthotropicPlateMaterial, PlateMaterial

    thickness = _read_field(args.thickness_field, args.field_at, "thickness") or args.thickness
    density = _read_field(args.density_field, args.field_at, "density") or args.density
    if args.orthotropic is None and args.bending_stiffness is None:
        poisson = {} if args.poisson is None else {"poisson_ratio": args.poisson}
        return PlateMaterial(youngs_modulus=args.modulus, density=density, thickness=thickness, **poisson)
    if args.principal_angle_field is not None:
        angle = _read_angle_field(args.principal_angle_field)
    else:
        angle = np.deg2rad(args.principal_angle_deg or 0.0)
    option = "--orthotropic" if args.orthotropic is not None else "--bending-stiffness"
    try:
        return OrthotropicPlateMaterial(density=density, thickness=thickness, principal_angle=angle,
                                        engineering_constants=args.orthotropic, rigidities=args.bending_stiffness)
    except ValueError as exc:
        if "positive definite" not in str(exc):
            raise
        raise ValueError(f"{option}: {exc}") from None


def output_paths(npz: str | None, vtu: str | None, png: str | None) -> dict[str, str]:
    """The files ``modes`` writes (key -> path): ``.npz`` appended to the model file (as :func:`modal.save`
    does), ``.png`` to a plot without a suffix (as matplotlib does)."""
    paths = {}
    if npz:
        paths["file"] = npz if npz.endswith(".npz") else npz + ".npz"
    if vtu:
        paths["vtu"] = vtu
    if png:
        paths["png"] = png if Path(png).suffix else png + ".png"
    return paths


def write_outputs(model, npz: str | None, vtu: str | None, png: str | None) -> dict:
    """Write the modal model, VTU and PNG (those given); all of them or, on a failure, none."""
    from .export import plot_modes, write_vtu
    from .model import save

    paths = output_paths(npz, vtu, png)
    writers = {"file": save, "vtu": write_vtu, "png": plot_modes}
    with staged_files({key: Path(p) for key, p in paths.items()}) as temps:
        for key, tmp in temps.items():
            with writing(tmp):  # a full disk's error, named by this file (its final name: staged_files)
                writers[key](model, tmp)
    return paths


def _check_modes_outputs(args, **inputs) -> None:
    """-o, --vtu, --png: new (or --overwrite), different files, none of them an input (``inputs``:
    more option -> path pairs)."""
    paths = output_paths(args.output, args.vtu, args.png)
    options = {"file": "-o", "vtu": "--vtu", "png": "--png"}
    if Path(args.output).is_dir():
        raise ValueError(f"-o {args.output!r} is a folder; give the modal model's file name (.npz)")
    for key, path in paths.items():
        check_new_file(path, args.overwrite, options[key])
    resolved = [Path(p).resolve() for p in paths.values()]
    if len(set(resolved)) < len(resolved):
        raise ValueError(f"-o, --vtu and --png must be different files, got {sorted(paths.values())}")
    inputs = {"mesh": args.mesh, "--thickness-field": args.thickness_field, "--density-field": args.density_field,
              "--principal-angle-field": args.principal_angle_field, "--veins": getattr(args, "veins", None), **inputs}
    for option, path in inputs.items():
        if path is not None and Path(path).resolve() in resolved:
            raise ValueError(f"{option} {path!r} is also an output file")


def _cmd_modes(args) -> dict:
    _check_modes_outputs(args)
    model = modal_model(args)
    return {**model.summary(), **write_outputs(model, args.output, args.vtu, args.png)}


class _RAISE:
    """A stand-in parser for :func:`check_material_arguments` whose errors are ValueErrors (one line)."""

    @staticmethod
    def error(message: str):
        raise ValueError(message)


def _cmd_modes_import(args) -> dict:
    """Measured modes fitted into the mesh's FE space (:mod:`modal.measured`), written as a modal model."""
    from .material import PAPER_WING
    from .measured import import_measured_modes

    check_material_arguments(_RAISE, args)
    _check_modes_outputs(args, measurement=args.measurement, **{"--frequencies": args.frequencies})
    isotropic = args.orthotropic is None and args.bending_stiffness is None
    equivalent = isotropic and args.modulus is None
    if equivalent:  # any modulus fits the same shapes; the equivalent one is stored
        args.modulus = PAPER_WING["modulus"]
    fit = import_measured_modes(mesh_from_args(args), material_from_args(args), args.measurement, args.frequencies,
                                element=args.element, modulus="equivalent" if equivalent else "given",
                                veins=veins_from_args(args))
    return {**fit.model.summary(), **fit.summary(), **write_outputs(fit.model, args.output, args.vtu, args.png)}


def add_material_options(p: argparse.ArgumentParser, defaults: dict | None, memory_option: bool = True,
                         measured: bool = False) -> None:
    """Mesh, material and modal-analysis options (``memory_option``: add ``--max-memory-gb``, which
    ``flapwing run`` takes from its flight options instead; ``measured``: the options of measured
    modes, without ``--modes`` and with an optional stiffness)."""
    d = defaults or {}
    req = defaults is None
    if memory_option:
        p.add_argument("--max-memory-gb", type=positive, default=4.0, metavar="GB",
                       help="refuse a modal analysis whose estimated memory exceeds this [GiB] (default 4)")
    law = p.add_mutually_exclusive_group(required=req and not measured)
    law.add_argument("--modulus", type=positive, default=d.get("modulus"),
                     help="Young's modulus E [Pa] of an isotropic plate" + (
                         " (measured modes: it does not change the fit; default: the equivalent modulus, whose "
                         "Rayleigh quotients match the measured frequencies)" if measured else
                         "" if req else f" (default {d.get('modulus'):g})"))
    law.add_argument("--orthotropic", type=four_numbers("E1,E2,G12,NU12"), metavar="E1,E2,G12,NU12",
                     help="orthotropic plate instead: moduli E1, E2, G12 [Pa] and nu12 [-] along the principal axes "
                          "1, 2 (D follows the thickness)")
    law.add_argument("--bending-stiffness", type=four_numbers("D11,D22,D12,D66"), metavar="D11,D22,D12,D66",
                     help="orthotropic plate instead: bending rigidities [N m] in the principal axes (uniform; "
                          "the thickness sets the mass only)")
    p.add_argument("--poisson", type=finite, default=None,
                   help="Poisson's ratio nu in (-1, 0.5) of the isotropic plate (default 0.3)")
    p.add_argument("--principal-angle-deg", type=finite, metavar="DEG",
                   help="orthotropic: angle of principal axis 1 from the chordwise x axis towards y [deg] (default 0)")
    p.add_argument("--principal-angle-field", metavar="FILE",
                   help="orthotropic: that angle per triangle [deg] (.npy, or text/CSV with one value per triangle)")
    p.add_argument("--density", type=positive, default=d.get("density"),
                   help="density rho [kg/m^3]" + ("" if req else f" (default {d.get('density'):g})"))
    p.add_argument("--thickness", type=positive, default=d.get("thickness"),
                   help="thickness h [m]" + ("" if req else f" (default {d.get('thickness'):g})"))
    p.add_argument("--thickness-field", metavar="FILE",
                   help="thickness per node or element [m] (.npy, or text/CSV with one value per entry)")
    p.add_argument("--density-field", metavar="FILE", help="density per node or element [kg/m^3]")
    p.add_argument("--field-at", choices=("node", "element"), default="node",
                   help="where the field files' values sit (default node)")
    if not measured:
        p.add_argument("--modes", type=positive_int, default=6, help="number of modes (default 6)")
    p.add_argument("--element", choices=("argyris", "morley"), default="argyris",
                   help="plate element (default argyris; see VALIDATION.md)")
    p.add_argument("--leading-edge", default="leading_edge", metavar="NAME",
                   help="name of the clamped boundary group in the mesh file (default leading_edge)")
    p.add_argument("--clamp-segment", type=finite, nargs=4, metavar=("X0", "Y0", "X1", "Y1"),
                   help="clamp every boundary edge on this segment [m] instead of a named group")
    p.add_argument("--veins", metavar="FILE",
                   help="veins as beams along mesh edges: JSON {\"veins\": [{\"name\", \"points\" [m], tube "
                        "(youngs_modulus, poisson_ratio, density, outer_diameter, wall_thickness) or EI, GJ, "
                        "mass_per_length}]} (an outline file with veins); see modal/veins.py")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_commands(sub) -> None:
    """Register ``mesh``, ``modes`` and ``modes-import`` on an argparse sub-parser set (see :mod:`rom.cli`)."""
    pm = sub.add_parser("mesh", help="mesh a wing planform with gmsh (leading edge named 'leading_edge')")
    pm.add_argument("kind", choices=("rectangle", "tapered", "ellington", "outline"),
                    help="a planform family (rectangle: --span --chord; tapered: --span --chord --taper; "
                         "ellington: --span --aspect-ratio --r2), or an outline file")
    pm.add_argument("points", nargs="?", help="outline file (CSV x,y[,leading_edge] or JSON) [m]; its veins "
                    "(JSON 'veins', or the CSV's companion NAME.veins.csv) are embedded as mesh line groups")
    pm.add_argument("--span", type=positive, help="span R [m] (root y = 0 to tip)")
    pm.add_argument("--chord", type=positive, help="chord c [m] (rectangle; a tapered wing's root chord)")
    pm.add_argument("--aspect-ratio", type=positive,
                    help="one wing's span / mean chord = R^2/S (half Ellington's 4R^2/S of a pair); "
                         "for rectangle and tapered, instead of --chord")
    pm.add_argument("--r2", type=positive, help="ellington: nondimensional second-moment radius of area, "
                                               "in [0.46, 0.66]")
    pm.add_argument("--taper", type=positive, help="tapered: tip chord / root chord, in (0, 1]")
    pm.add_argument("--size", type=positive, help="target element size [m] (default mean chord / 5)")
    pm.add_argument("-o", "--output", required=True, help="mesh file to write (.msh, .vtu, ...)")
    add_overwrite_option(pm, "mesh file")
    pm.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pm.set_defaults(func=_cmd_mesh)

    pd = sub.add_parser("modes", help="clamped-leading-edge plate modes of a planar triangle mesh")
    pd.add_argument("mesh", help="mesh file meshio reads (.msh, .vtu, .inp, ...), metres, planar")
    add_material_options(pd, None)
    pd.add_argument("-o", "--output", required=True, help="modal model file to write (.npz)")
    pd.add_argument("--vtu", help="also write the mode shapes to this VTU file (ParaView)")
    pd.add_argument("--png", help="also plot the mode shapes to this PNG file")
    add_overwrite_option(pd, "-o, --vtu or --png file")
    pd.set_defaults(func=_cmd_modes)

    pi = sub.add_parser("modes-import", help="measured modes (vibrometry, CSV or UFF) fitted to a planar mesh: a modal "
                        "model file for `flapwing fly`")
    pi.add_argument("mesh", help="mesh file meshio reads (.msh, .vtu, .inp, ...), metres, planar")
    pi.add_argument("measurement", help="mode shapes at scattered points: CSV (x,y,w_1,...) or UFF (.uff/.unv: "
                    "dataset 15 or 2411 with 55 mode shapes or 58 FRFs); see README")
    pi.add_argument("--frequencies", metavar="FILE", help="CSV 'frequency_hz,damping_ratio', one line per mode (for "
                    "CSV shapes and UFF FRFs)")
    add_material_options(pi, None, memory_option=False, measured=True)
    pi.add_argument("-o", "--output", required=True, help="modal model file to write (.npz)")
    pi.add_argument("--vtu", help="also write the fitted mode shapes to this VTU file (ParaView)")
    pi.add_argument("--png", help="also plot the fitted mode shapes to this PNG file")
    add_overwrite_option(pi, "-o, --vtu or --png file")
    pi.set_defaults(func=_cmd_modes_import)


def check_material_arguments(parser: argparse.ArgumentParser, args) -> None:
    """Thickness and density must each come as a number or a field file; the principal-angle options
    need an orthotropic plate, and ``--poisson`` an isotropic one."""
    if args.thickness is None and args.thickness_field is None:
        parser.error("give --thickness [m] or --thickness-field FILE")
    if args.density is None and args.density_field is None:
        parser.error("give --density [kg/m^3] or --density-field FILE")
    orthotropic = args.orthotropic is not None or args.bending_stiffness is not None
    if orthotropic and args.poisson is not None:
        parser.error("--poisson is the isotropic plate's; --orthotropic takes nu12 (--bending-stiffness D12)")
    for option in ("principal_angle_deg", "principal_angle_field"):
        if not orthotropic and getattr(args, option) is not None:
            parser.error(f"--{option.replace('_', '-')} needs an orthotropic plate (--orthotropic or "
                         "--bending-stiffness)")
    if args.principal_angle_deg is not None and args.principal_angle_field is not None:
        parser.error("give --principal-angle-deg or --principal-angle-field, not both")
