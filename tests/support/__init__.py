"""Helpers shared by the tests: shapes, dataset layouts, fixtures, saved maps."""
