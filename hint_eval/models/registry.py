"""The one model registry: plugins of the entry-point group ``hint_bench.models``, loaded lazily.

Entry points are read as ``name -> "module:Class"`` strings; a plugin's module is imported only
when that model is asked for, so listing models never imports torch. The paper's short names
(``tran stg mlp fuse``) are aliases of the baselines.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from hint_eval.api import Model, validate_model_class
from hint_eval.errors import ModelLoadError, UnknownModelError
from schemas.kit.suggest import did_you_mean

GROUP = "hint_bench.models"
ALIASES: dict[str, str] = {"tran": "trans", "stg": "stgcnn", "mlp": "simlpe", "fuse": "fusion"}

# Registered in-process (tests, notebooks): name -> "module:Class" or a class.
_EXTRA: dict[str, str | type[Model]] = {}


def _entry_points() -> dict[str, str]:
    return {ep.name: ep.value for ep in entry_points(group=GROUP)}


def available() -> dict[str, str]:
    """Every registered model name -> where it comes from (``"module:Class"``), sorted by name."""
    found = _entry_points()
    for name, target in _EXTRA.items():
        found[name] = target if isinstance(target, str) else f"{target.__module__}:{target.__qualname__}"
    return dict(sorted(found.items()))


def register(name: str, target: str | type[Model]) -> None:
    """Register ``target`` under ``name`` for this process (entry points are the permanent way)."""
    _EXTRA[name] = target


def registered_here(name: str) -> bool:
    """Whether ``name`` (an alias works too) is one of :func:`register`'s, so known in this process only.

    A worker process (``hint-eval run --threads N``) sees the entry points but not these.
    """
    return canonical_name(name) in _EXTRA


def unregister(name: str) -> None:
    """Remove a model registered with :func:`register` (no-op if absent)."""
    _EXTRA.pop(name, None)


def canonical_name(name: str) -> str:
    """Resolve an alias to the registered name; raise :class:`UnknownModelError` with suggestions."""
    known = available()
    if name in known:
        return name
    if name in ALIASES and ALIASES[name] in known:
        return ALIASES[name]
    choices = sorted(set(known) | {a for a, t in ALIASES.items() if t in known})
    hint = did_you_mean(name, choices)
    raise UnknownModelError(
        f"unknown model {name!r}.{hint} Registered models: {', '.join(known) or '(none)'}"
        f" (aliases: {', '.join(f'{a}={t}' for a, t in ALIASES.items())}). A model is found through the "
        f"'{GROUP}' entry-point group of an installed package: see docs/adding-a-model.md."
    )


def model_class(name: str) -> type[Model]:
    """Import and return the class registered as ``name`` (an alias works too)."""
    name = canonical_name(name)
    extra = _EXTRA.get(name)
    if extra is not None and not isinstance(extra, str):
        cls = extra
    else:
        target = extra if isinstance(extra, str) else _entry_points()[name]
        cls = _import(name, target)
    try:
        validate_model_class(cls)
    except TypeError as exc:
        raise ModelLoadError(f"model {name!r} ({target_of(name)}): {exc} See docs/adding-a-model.md.") from None
    return cls


def target_of(name: str) -> str:
    """The ``"module:Class"`` string registered for ``name``."""
    return available()[canonical_name(name)]


def _import(name: str, target: str) -> type:
    import importlib

    module_name, _, attribute = target.partition(":")
    try:
        module = importlib.import_module(module_name)
        obj = module
        for part in attribute.split("."):
            obj = getattr(obj, part)
    except ModuleNotFoundError as exc:
        from schemas.kit.extras import explain_missing_module

        missing = explain_missing_module(exc, what=f"model {name!r}")
        if missing is None:
            raise ModelLoadError(f"model {name!r} is registered as {target!r} but cannot be imported "
                                 f"(ModuleNotFoundError: {exc}). Reinstall the package that provides it.") from None
        raise ModelLoadError(str(missing)) from None
    except (ImportError, AttributeError) as exc:
        raise ModelLoadError(
            f"model {name!r} is registered as {target!r} but cannot be imported ({type(exc).__name__}: {exc}). "
            f"Reinstall the package that provides it (pip install -e . for the baselines)."
        ) from None
    return obj


def create(name: str, weights: str | Path | None = None, pretrained: bool = True,
           data_version: str | None = None) -> Model:
    """A ready model: loaded from ``weights`` if given, else its shipped weights (``pretrained``), else fresh.

    The shipped weights are those of dataset ``data_version`` (None: the default version).

    A model that ships no weights (``pretrained`` raises NotImplementedError) is returned fresh;
    a trainable one then needs :meth:`Model.fit` before predicting.
    """
    cls = model_class(name)
    if weights is not None:
        path = Path(weights)
        if not path.exists():
            raise ModelLoadError(
                f"weights {path} for model {cls.name!r} do not exist. Expected a folder written by "
                f"{cls.__name__}.save(); train it with 'hint-eval train --models {cls.name}'."
            )
        return cls.load(path)
    if pretrained:
        try:
            return call_with_version(cls.pretrained, data_version)
        except NotImplementedError:
            pass
    return cls()


def call_with_version(method: Any, version: str | None) -> Any:
    """``method(version=version)`` when it takes a ``version`` argument, else ``method()`` (older plugins)."""
    import inspect

    try:
        takes = "version" in inspect.signature(method).parameters
    except (TypeError, ValueError):
        takes = False
    return method(version=version) if takes else method()
