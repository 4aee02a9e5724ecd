"""The README's walk-through runs as written (shell steps through the CLI, then the Python block)."""

import json
import re
import shlex
from pathlib import Path

from flapwing.rom.cli import main

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()
ROOT = Path(__file__).resolve().parent.parent


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_walkthrough(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "meshes").symlink_to(ROOT / "meshes")
    commands = [c for block in _blocks("bash") for c in block.replace("\\\n", " ").splitlines()
                if c.startswith(("flapwing mesh", "flapwing modes", "flapwing fly"))]
    assert len(commands) == 8
    for command in commands:
        assert main(shlex.split(command)[1:]) == 0, command
    capsys.readouterr()
    csv = re.search(r"```\n(# x \[m\].*?)```", README, flags=re.S).group(1)
    (tmp_path / "wing.csv").write_text(csv)
    assert main(["mesh", "outline", "wing.csv", "-o", "wing.msh"]) == 0
    namespace = {}
    for block in _blocks("python"):  # in order: the second block uses the first one's model
        exec(compile(block, "README.md", "exec"), namespace)
    from flapwing.rom.kinematics import kinematics_from_dict

    spec = json.loads(_blocks("json")[0])
    assert kinematics_from_dict(spec).frequency == 10
    import tomllib

    from flapwing.rom.sweep import expand

    assert len(expand(tomllib.loads(_blocks("toml")[0]))) == 7 * 2 + 1
