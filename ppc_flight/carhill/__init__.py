"""carhill."""
