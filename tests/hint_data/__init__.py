"""Tests of the hint_data package."""
