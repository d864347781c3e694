"""HINT-Bench evaluation: model plugins, submissions, metrics, scoring, runner, leaderboard."""

__version__ = "0.1.0"
