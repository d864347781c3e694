"""Small helpers that every HINT-Bench package shares (generator, hint_data, hint_eval, baselines).

Each is written once: ``sha256`` (of files and bytes), ``atomic`` (the writer through a temporary
name), ``suggest`` ("did you mean"), ``version`` (from the package metadata), ``extras`` (the
missing optional extra named in one paragraph) and ``clikit`` (the click plumbing of all three
command groups). They live under :mod:`schemas` because that package imports nothing of the
project, so every package may import it without bending the dependency direction (docs/design.md
section 1): the generator imports none of the others, yet its commands need the same CLI plumbing
as ``hint-data`` and ``hint-eval``. Code that belongs to one job lives with that job (the release
metadata writers are in :mod:`generator.release.card`). Modules here import only the standard
library and click.
"""
