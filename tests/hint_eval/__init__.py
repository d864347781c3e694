"""Tests of the hint_eval package."""
