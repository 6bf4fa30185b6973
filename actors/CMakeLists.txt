# actors: see README.md
