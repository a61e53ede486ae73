"""A fictitious lab's plug-ins for the study platform (used by the platform's tests)."""
