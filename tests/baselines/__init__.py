"""Tests of the baselines package."""
