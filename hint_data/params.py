"""Argument checks for hint_data's public functions, in the project's one wording (schemas.kit.params).

"The 'split' parameter of load_train must be one of 'train', 'val', 'test'. Got 'tran' instead.
Did you mean 'train'? ..."

The constraints are declared here as data (:class:`schemas.kit.params.Param`) for the loaders,
:func:`hint_data.get` and :func:`hint_data.iter_snapshots` that check them; other packages check
a noise level against the same declaration, :data:`NOISE` (the runner does).
"""

from __future__ import annotations

from typing import Any

import schemas
from hint_data.errors import InvalidParameterError
from schemas.kit.params import Near, OneOf, Param

LAYOUT: dict[str, Any] = schemas.layout()  # not hint_data.release: keep the CLI's --help free of pandas
NOISE_LEVELS: tuple[float, ...] = tuple(LAYOUT["noise_levels"])

MODALITIES: tuple[str, ...] = ("lidar", "skeleton", "both")
SPLITS: tuple[str, ...] = tuple(LAYOUT["splits"])
TRIGGER_TYPES: tuple[str, ...] = tuple(LAYOUT["triggers"])
SOURCES: tuple[str, ...] = ("auto", "download", "regenerate")

#: A released noise level (sigma, m); every function that takes one checks it against this.
NOISE = Param("noise", Near(NOISE_LEVELS), fix="The test inputs are released at these sigmas only.")
MODALITY = Param("modality", OneOf(MODALITIES), fix="'both' joins the lidar and skeleton columns.")
SPLIT = Param("split", OneOf(SPLITS), caller="load_train",
              fix="The training corpus is split 60/20/20 by episode; the test set is load_test_inputs.")
SOURCE = Param("source", OneOf(SOURCES), caller="get",
               fix="'auto' downloads when a mirror is registered and regenerates otherwise.")
TRIGGER_TYPE = Param("trigger_type", OneOf(TRIGGER_TYPES), caller="iter_snapshots", optional=True,
                     fix="None selects both kinds.")
#: The released trigger values of each trigger type (None: of either).
TRIGGER_VALUE: dict[str | None, Param] = {
    kind: Param("trigger_value", OneOf(tuple(sorted({v for t, vals in LAYOUT["triggers"].items()
                                                     if kind in (None, t) for v in vals}))),
                caller="iter_snapshots", optional=True,
                fix="Spatial values are metres, temporal values seconds; None selects every value.")
    for kind in (None, *TRIGGER_TYPES)
}


def check(param: Param, value: Any, caller: str) -> Any:
    """``value`` when ``param`` allows it (normalized), else :class:`InvalidParameterError` naming ``caller``."""
    return param.check(value, InvalidParameterError, caller=caller)


def check_noise(value: Any, caller: str, name: str = "noise") -> float:
    """Return the released noise level equal to ``value`` (within 1e-9), else raise."""
    return NOISE.check(value, InvalidParameterError, caller=caller, name=name)


def check_trigger_value(trigger_type: str | None, value: Any, caller: str) -> int | None:
    """Return ``value`` when it is a released threshold of ``trigger_type`` (None passes), else raise."""
    return check(TRIGGER_VALUE[trigger_type], value, caller)
