"""The library's rooms: the Library facade hands each call to one of these (store, catalog, training,
composer, evaluator, solve, scheduler), and they share the knowledge base through the store."""
