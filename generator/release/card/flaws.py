"""The data card's "Known flaws of this release" section, for release 1.0 (the ``default`` world) only.

1.0 stays regenerable byte for byte for the paper's protocol: its data files never change, but
its card states what the audit of issue 10 found (docs/dataset.md). The per-class wall-contact,
camera and track shares are computed from the release's own frames, as every other section; the
count of frames with coordinates but no visibility and the probe figures were measured on the
registered release (``hint-data audit 1.0`` on the test snapshots; the audit needs scikit-learn and
about as long as the build, so the build quotes it instead of running it). Only the registered
build (1.0's own size and seed) states them as its own; any other build of the default world
(``--version 1.0 --episodes-per-class 5``) quotes them as the registered release's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.release.card.world import LABELS, world_bar_misses, world_shares
from generator.release.versions import Preset, preset
from generator.world_stats import WALL_CONTACT_M

#: ``hint-data audit 1.0`` (test snapshots, fit on the training split): accuracy % at the reference
#: condition and at the 1 s and 9 s temporal and 1 m spatial triggers.
AUDIT_1_0: dict[str, tuple[float, float, float, float]] = {
    "presence": (46.7, 38.0, 69.0, 59.1), "position": (64.2, 32.7, 87.0, 94.6),
    "speed": (75.3, 44.0, 84.3, 78.5), "metadata": (41.8, 33.3, 33.3, 92.5),
    "trigger_table": (87.7, 87.7, 87.7, 92.5), "ceiling": (93.5, 49.0, 97.0, 96.2),
}
GHOST_FRAMES = {"train": 179, "val": 84, "test": 38}  # split of train/skeleton.parquet -> frames


def is_registered_1_0(p: Preset) -> bool:
    """True for the registered 1.0 build (its version, size and seed), the one the quoted figures were measured on."""
    return p.version == "1.0" and p == preset("1.0")


def flaws_section(card: Any) -> list[str]:
    """The section's Markdown pieces (none for a named world: 2.0 and its builds fixed these flaws)."""
    if card.preset.config != "default":
        return []
    own = is_registered_1_0(card.preset)
    # another build's frames differ: its figures are the registered release's, said so where they are quoted
    of_registered = "" if own else " on the registered 1.0 release"
    inputs = card.inputs
    shares = world_shares(inputs)
    level = inputs["test"]["levels"][min(inputs["test"]["levels"])]
    labels = np.concatenate([inputs["train"]["labels"], inputs["test"]["labels"]])
    person = np.concatenate([inputs["train"]["person"], level["person"]])
    in_view = {name: float(person[labels == lab].mean()) for lab, name in enumerate(LABELS) if (labels == lab).any()}
    pct = "{:.1f} %".format
    rows = [f"| {name} | {pct(100 * s['wall_contact'])} | {pct(100 * in_view[name])} | "
            f"{pct(100 * s['detected_in_camera_range'])} | {pct(100 * s['valid_track'])} |"
            for name, s in shares.items()]
    misses = world_bar_misses(shares)
    walls = ", ".join(f"{name} {pct(100 * s['wall_contact'])}" for name, s in shares.items())
    seen = ", ".join(f"{name} {pct(100 * v)}" for name, v in in_view.items())
    audit = [f"| {probe} | {ref:.1f} % | {t1:.1f} % | {t9:.1f} % | {s1:.1f} % |"
             for probe, (ref, t1, t9, s1) in AUDIT_1_0.items()]
    ghosts = sum(GHOST_FRAMES.values())
    return ["\n\n## Known flaws of this release\n",
            "Release 1.0 is kept, byte for byte in its data files, for the paper's protocol. An audit made after "
            "it was published (small probes fit on the training split, scored on the test snapshots) shows that "
            "its data let a model score on simulator artefacts rather than on intention. Release 2.0 fixes each "
            "point below; use it for new work and compare with 1.0 only beside the paper. The shares are "
            "computed from this release's frames; the frame count and the probe figures were measured on the "
            "registered 1.0 release (100 training and 100 test episodes per class, seed 1)"
            + ("" if own else f", not on this build ({card.preset.train_per_class} training and "
               f"{card.preset.test_per_class} test episodes per class, seed {card.preset.seed}): run "
               "`hint-data audit` on it for its own figures") + ".\n",
            f"- **Adversaries hug the walls.** Share of frames with the body centre within {WALL_CONTACT_M} m of a "
            f"wall (training corpus and test set, sigma 0): {walls}. Touching a wall almost means adversarial.",
            f"- **The camera sees the classes very differently.** Share of frames with a person in the skeleton "
            f"stream: {seen}. Presence alone scores {AUDIT_1_0['presence'][0]:.1f} % at the "
            f"reference condition and {AUDIT_1_0['presence'][2]:.1f} % at the 9 s trigger{of_registered}; the "
            "skeleton works as a presence and range sensor.",
            (f"- **{ghosts} frames of `train/skeleton.parquet` carry landmark coordinates while every visibility is "
             f"0** ({GHOST_FRAMES['train']} in split train, {GHOST_FRAMES['val']} in val, {GHOST_FRAMES['test']} in "
             "the hold-out): a side-on person at the edge of the view whose in-view landmarks are all "
             "self-occluded. A frame without a person should be all zeros; treat these as empty." if own else
             f"- **Some frames of `train/skeleton.parquet` carry landmark coordinates while every visibility is "
             f"0** ({ghosts} in the registered 1.0 release: {GHOST_FRAMES['train']} in split train, "
             f"{GHOST_FRAMES['val']} in val, {GHOST_FRAMES['test']} in the hold-out; not counted in this build): a "
             "side-on person at the edge of the view whose in-view landmarks are all self-occluded. A frame without "
             "a person should be all zeros; treat these as empty."),
            "- **Test labels leak through the ids.** A test episode id is the first 12 hex digits of "
            "`sha256(\"hint-1.0:test:<base seed>:<label>:<k>\")`, a public recipe with the label inside "
            "(`generator/release/versions.py`, base seed in the manifest), so every test label can be recomputed "
            "from its id. 2.0 keys its ids (`--id-key`).",
            f"- **The trigger table carries future information.** An episode's whole trigger table (which spatial "
            f"triggers it reaches, and when) predicts {AUDIT_1_0['trigger_table'][0]:.1f} % of the "
            f"snapshots at the reference condition and {AUDIT_1_0['trigger_table'][1]:.1f} % even at the 1 s "
            f"trigger{of_registered}, where "
            f"the window-summary ceiling reaches {AUDIT_1_0['ceiling'][1]:.1f} %. Do not feed it to a model.",
            "- **The reference condition is saturated.** The small-model ceiling on window summaries reaches "
            f"{AUDIT_1_0['ceiling'][0]:.1f} % at the reference condition{of_registered} (2.0's gate allows 92 %), "
            f"and last-frame position ({AUDIT_1_0['position'][0]:.1f} %) and speed ({AUDIT_1_0['speed'][0]:.1f} %) "
            "probes pass 2.0's 50 % shortcut limit, so 1.0 would fail 2.0's gate.\n",
            "Per-class shares (training corpus and test set, sigma 0; *detected in camera range*: among frames "
            "within the camera's depth range, the share with a person in the skeleton stream):\n",
            "| class | wall contact | person in view | detected in camera range | valid track |",
            "|---|---|---|---|---|", *rows,
            "\n2.0's world bars (docs/design.md section 11): " + ("met." if not misses else "missed: "
                                                                  + "; ".join(misses) + "."),
            "\nShortcut audit of the registered release (`hint-data audit 1.0`, test snapshots; accuracy, chance "
            "33.3 %; rerun it to check):\n",
            "| probe | reference (3 m + 5 s) | 1 s | 9 s | 1 m |", "|---|---|---|---|---|", *audit]
