"""Robot profiles: what each robot brings beyond its robot file (its built-in tasks and their rewards)."""
