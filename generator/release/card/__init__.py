"""Describing a release: the data card, the tool metadata (Hugging Face README, Croissant), a figure.

``datacard`` renders ``DATACARD.md`` from the data (with its ``world`` and ``flaws`` sections);
``metadata`` writes ``README.md`` (``huggingface``) and ``croissant.json`` (``croissant``) for the
release writer and, imported lazily, for ``hint-data export-public``; ``figure`` draws one recorded
test episode (``hint-gen render --release``). Nothing here imports the build or the audit.
"""
