"""`synth serve`: the design studio, a local web app on the public API (the ``serve`` extra: Starlette, uvicorn).

:func:`synth.app.serve.app.create_app` builds the ASGI app; the page is plain HTML, CSS and a JavaScript module
served from ``synth/serve/static`` (no build step, nothing fetched from the internet).
"""
