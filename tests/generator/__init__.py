"""Tests of the generator package."""
