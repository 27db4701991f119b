# tests/support: filled in by its issue
