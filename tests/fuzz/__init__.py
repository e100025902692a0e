"""The hostile-input corpus: generated cases and the runner that classifies them."""
