"""The scripts compared: a reference tree's release, its examples, their scratch copies."""

from __future__ import annotations

import shutil
from pathlib import Path

#: Releases by the commit their tree was unpacked from (``/tmp/ref/<commit>``).
KNOWN_COMMITS = {"5f4b290": "classic", "8f00bdc": "v1.0.0", "b23069e": "V2.0.0"}


def detect_release(reference: Path) -> str:
    """``classic``, ``v1.0.0`` or ``V2.0.0`` for a reference tree (its folder name or files)."""
    for commit, release in KNOWN_COMMITS.items():
        if reference.name.startswith(commit):
            return release
    abc = reference / "rps" / "robotarium_abc.py"
    text = abc.read_text(errors="replace") if abc.is_file() else ""
    if "class ARobotarium" in text:
        return "V2.0.0"
    if "collision_offset" in text:
        return "v1.0.0"
    return "classic"


def find_examples(tree: Path) -> list[Path]:
    """Scripts under ``tree/rps/examples`` that create a Robotarium, sorted."""
    examples = tree / "rps" / "examples"
    return sorted(
        path
        for path in examples.rglob("*.py")
        if path.name != "__init__.py" and "Robotarium(" in path.read_text(errors="replace")
    )


def script_label(script: Path, reference: Path) -> str:
    """The script's path under ``rps/examples`` when it lies there, else its file name."""
    try:
        return str(script.resolve().relative_to((reference / "rps" / "examples").resolve()))
    except ValueError:
        return script.name


def scratch_copy(script: Path, where: Path) -> Path:
    """Copy ``script`` with what it may need into ``where``; the copy's path.

    A script inside an ``rps`` tree (``…/rps/examples/…``) gets a copy of that whole ``rps``
    tree (about 2 MB), at the same place in it: its sibling modules, data files and
    ``rps.examples`` imports are there, and a shim that tells the release by the tree the
    script sits in still sees it. Any other script gets the files of its own folder (not its
    subfolders: a script in a large folder must not copy all of it). Either way the files a
    script writes land in the copy, never in the reference tree.
    """
    resolved = script.resolve()
    tree = next(
        (
            parent
            for parent in resolved.parents
            if parent.name == "rps" and (parent / "robotarium.py").is_file()
        ),
        None,
    )
    if tree is not None:
        shutil.copytree(tree, where / "rps", ignore=shutil.ignore_patterns("__pycache__"))
        return where / "rps" / resolved.relative_to(tree)
    target = where / script.parent.name
    target.mkdir(parents=True)
    for path in script.parent.iterdir():
        if path.is_file():
            shutil.copy2(path, target / path.name)
    return target / script.name
