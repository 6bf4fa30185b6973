# bridge: see README.md
