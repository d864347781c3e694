"""Model metadata for Table 1 and the leaderboard: from a submission's meta.json or the model registry.

The summary CSV carries scores only. Modality, architecture, trainable, parameters, hardware,
code link and who measured the latency come from each submission's ``meta.json``
(``schemas/submission-meta.schema.json``) or, for a registered model, from its plugin class.
Either source may be absent: the report then leaves those columns blank.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from hint_eval.report.data import normalise_device
from hint_eval.report.tables import ModelMeta
from hint_eval.scoring.results import MEASURED_BY

RUNNER = MEASURED_BY
"""``measured_by`` value the toolkit's runner writes (:data:`hint_eval.scoring.results.MEASURED_BY`); anything else is
self-reported."""


def latency_source(measured_by: object) -> str:
    """``"measured"`` when the toolkit's runner made the figure, else ``"self-reported"``."""
    return "measured" if str(measured_by or "").strip().lower() == RUNNER else "self-reported"


def meta_from_json(meta: Mapping[str, Any]) -> ModelMeta:
    """A :class:`ModelMeta` from a (validated) meta.json document."""
    sources = {normalise_device(item.get("device")): latency_source(item.get("measured_by"))
               for item in meta.get("latency", []) or [] if isinstance(item, Mapping)}
    params = meta.get("parameters")
    return ModelMeta(
        modality=str(meta.get("modality", "") or ""),
        architecture=str(meta.get("description", "") or ""),
        trainable=meta.get("trainable") if isinstance(meta.get("trainable"), bool) else None,
        parameters=int(params) if isinstance(params, int) and not isinstance(params, bool) else None,
        hardware=str(meta.get("hardware", "") or ""),
        code_url=str(meta.get("code_url", "") or ""),
        latency_source=sources,
    )


def registry_meta(models: Iterable[str]) -> dict[str, ModelMeta]:
    """Metadata of the registered models among ``models`` (class attributes; docstring's first line).

    Models that are not registered, or whose plugin cannot be imported, are left out: their
    metadata stays blank rather than failing the report.
    """
    from hint_eval.errors import EvalError
    from hint_eval.models import registry

    known = registry.available()
    out: dict[str, ModelMeta] = {}
    for name in models:
        if name not in known and registry.ALIASES.get(name) not in known:
            continue
        try:
            cls = registry.model_class(name)
        except EvalError:
            continue
        doc = (cls.__doc__ or "").strip().splitlines()
        out[name] = ModelMeta(
            modality=str(getattr(cls, "modality", "") or ""),
            architecture=doc[0].rstrip(".") if doc else "",
            trainable=bool(getattr(cls, "trainable", True)),
            code_url=str(getattr(cls, "code_url", "") or ""),
        )
    return out


def merge_meta(primary: Mapping[str, ModelMeta], fallback: Mapping[str, ModelMeta]) -> dict[str, ModelMeta]:
    """Field by field: ``primary`` wins where it has a value, ``fallback`` fills the blanks."""
    out = dict(fallback)
    for name, meta in primary.items():
        base = fallback.get(name)
        if base is None:
            out[name] = meta
            continue
        out[name] = ModelMeta(
            modality=meta.modality or base.modality,
            architecture=meta.architecture or base.architecture,
            trainable=meta.trainable if meta.trainable is not None else base.trainable,
            parameters=meta.parameters if meta.parameters is not None else base.parameters,
            hardware=meta.hardware or base.hardware,
            code_url=meta.code_url or base.code_url,
            latency_source={**base.latency_source, **meta.latency_source},
        )
    return out
