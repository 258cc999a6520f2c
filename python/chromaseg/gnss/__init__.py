"""GNSS line of sight from sky masks (placeholder, filled below)."""
