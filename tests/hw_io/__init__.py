"""Tests of the hw_io package."""
