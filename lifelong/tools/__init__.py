"""Tools around the library: the benchmark, the demo, the generated format docs, figures and the HTML site."""
