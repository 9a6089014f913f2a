"""Every package states its public names, and the root re-exports every public error.

A package's ``__all__`` lists either names it re-exports (each must be an attribute with a
docstring) or its public submodules (each must exist; they are not imported here, so a
module of an extra, e.g. ``io.serial_port``, needs no extra installed). A package that
lists submodules lists all of them: a new module is a decision about the public surface.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from pathlib import Path

import pytest

import intelligent_lead
from intelligent_lead import errors

ROOT = Path(intelligent_lead.__file__).parent
PACKAGES = sorted(
    ".".join(("intelligent_lead", *p.parent.relative_to(ROOT).parts))
    for p in ROOT.rglob("__init__.py")
)


def _submodules(package: str) -> set[str]:
    folder = ROOT.joinpath(*package.split(".")[1:])
    return {
        p.stem if p.suffix == ".py" else p.name
        for p in folder.iterdir()
        if not p.name.startswith("_")
        and (p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists()))
    }


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_states_its_public_names(package: str) -> None:
    module = importlib.import_module(package)
    assert module.__doc__, f"{package} has no docstring"
    names = getattr(module, "__all__", None)
    assert isinstance(names, list), f"{package} has no __all__"
    assert names, f"{package}.__all__ is empty"
    assert len(set(names)) == len(names), f"{package}.__all__ has duplicates"
    submodules = _submodules(package)
    listed_modules = {n for n in names if n in submodules and not hasattr(module, n)}
    for name in names:
        if name in listed_modules:
            assert importlib.util.find_spec(f"{package}.{name}") is not None, name
            continue
        assert hasattr(module, name), f"{package}.__all__ names a missing {name!r}"
        obj = getattr(module, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__doc__, f"{package}.{name} has no docstring"
    if listed_modules:
        missing = submodules - set(names)
        assert not missing, f"{package}: public modules missing from __all__: {sorted(missing)}"


def test_the_root_re_exports_every_public_error() -> None:
    public_errors = {
        name
        for name, obj in vars(errors).items()
        if inspect.isclass(obj)
        and issubclass(obj, errors.IntelligentLeadError)
        and not name.startswith("_")
    }
    assert public_errors
    assert public_errors <= set(intelligent_lead.__all__), public_errors - set(
        intelligent_lead.__all__
    )
    for name in public_errors:
        assert getattr(intelligent_lead, name) is getattr(errors, name)
