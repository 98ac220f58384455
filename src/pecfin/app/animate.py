def animate(result, path=None, **o):
    pass
