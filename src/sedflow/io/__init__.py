"""Storage and exports (no physics)."""
