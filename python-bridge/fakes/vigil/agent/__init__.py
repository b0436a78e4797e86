"""FAKE ``vigil.agent``."""
