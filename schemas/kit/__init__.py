"""Small helpers that every HINT-Bench package shares (generator, hint_data, hint_eval, baselines).

They live under :mod:`schemas` because that package imports nothing of the project, so every
package may import it without bending the dependency direction (docs/design.md section 1):
the generator imports none of the others, yet its commands need the same CLI plumbing as
``hint-data`` and ``hint-eval``. Modules here import only the standard library and click.
"""
