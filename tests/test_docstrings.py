"""Every public class, function, method and property has a complete docstring.

The check runs numpydoc's validator on each public object and fails on the
codes in ``CHECKS``: a missing docstring, parameters that the docstring does
not document or that the signature does not have, a parameter or return
value without a description, and a missing Returns section. numpydoc is part
of the test install: the check always runs.
"""

import importlib
import inspect

import pytest
from numpydoc import validate

MODULES = [
    "sklearn_kbm",
    "sklearn_kbm.datasets",
    "sklearn_kbm.baselines",
    "sklearn_kbm.metrics",
    "sklearn_kbm.io",
    "sklearn_kbm.distributed",
    "sklearn_kbm.estimation",
    "sklearn_kbm.evaluators",
    "sklearn_kbm.experiments",
]

#: GL08: no docstring; PR01: parameters not documented; PR02: unknown
#: parameters documented; PR07: a parameter without a description; RT01: no
#: Returns section; RT03: a return value without a description.
CHECKS = {"GL08", "PR01", "PR02", "PR07", "RT01", "RT03"}


def _is_member(value):
    """A function (plain, class or static method) or a property."""
    if isinstance(value, (classmethod, staticmethod)):
        value = value.__func__
    return inspect.isfunction(value) or isinstance(value, property)


def _public_objects():
    names = []
    for module_name in MODULES:
        module = importlib.import_module(module_name)
        for name in module.__all__:
            if name.startswith("__") and name.endswith("__"):
                continue
            obj = getattr(module, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            qualname = f"{module_name}.{name}"
            names.append(qualname)
            if inspect.isclass(obj):
                # its own members and those it inherits from the package's
                # classes (fit, predict, the components), each once
                seen = set()
                for klass in inspect.getmro(obj):
                    if not klass.__module__.startswith("sklearn_kbm"):
                        continue
                    for attr, value in vars(klass).items():
                        if attr.startswith("_") or attr in seen:
                            continue
                        seen.add(attr)
                        if _is_member(value):
                            names.append(f"{qualname}.{attr}")
    return names


PUBLIC_OBJECTS = _public_objects()


def test_public_objects_collected():
    assert len(PUBLIC_OBJECTS) > 0
    assert len(PUBLIC_OBJECTS) == len(set(PUBLIC_OBJECTS))


@pytest.mark.parametrize("name", PUBLIC_OBJECTS, ids=PUBLIC_OBJECTS)
def test_docstring(name):
    result = validate.validate(name)
    errors = [
        f"{code}: {message}" for code, message in result["errors"] if code in CHECKS
    ]
    assert not errors, f"{name}:\n" + "\n".join(errors)
