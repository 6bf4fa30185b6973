# model_server: see README.md
