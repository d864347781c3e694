"""The audit (docs/design.md sections 11 and 13): shortcut, summary and modality probes, the commitment probe,
the latent ceiling, reading a release, the build gate.

Layers, lowest first: ``head_cues`` (the head's yaw read from the face landmarks) < ``features``
(the probes' inputs) < ``profile`` (what a world's audit runs and what its gate allows) < ``probes``
(the gradient-boosted fits, in forked processes) and ``scoring`` (figures with episode-bootstrap
intervals) < ``ceiling`` (the exact latent ceiling) and ``truth`` (ground-truth episodes the audit
simulates, kinematics) < ``commitment`` (the fingerprint probe and the ceiling's entries) <
``document`` (audit.json, the gate's verdict, the manifest entry) < ``markdown`` (the card's
section) and ``run`` (everything on arrays) < ``folder`` (reading a release folder) < ``gate`` (the
build's). ``hint-data audit`` imports ``folder`` lazily, so a finished release's audit is the same
computation as its build's gate.
"""
