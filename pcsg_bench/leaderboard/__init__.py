"""CARLA-leaderboard metrics, the evaluator and reports."""
