"""Fixtures of the Python client's tests (service_fixtures.py has them, so
that the service's own Python tests in tests/python share them)."""

from service_fixtures import instance  # noqa: F401
