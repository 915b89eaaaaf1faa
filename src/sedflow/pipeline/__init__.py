"""Thin layer chaining the stages: configuration, caching, studies."""
