"""Collected data on disk: versioned npz files and the per-stage trajectory store."""
