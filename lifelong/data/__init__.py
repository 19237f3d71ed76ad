"""Package data: the built-in stream and limit files that `experiment stream` and `experiment limit` use by default."""
