"""The experiment layer: what turns simulated trials into results a reader looks at."""
