"""Watching live shows through the course server (docs/live-view.md).

:class:`~server.watch.show.WatchedShow` describes a running show, the
:class:`~server.watch.registry.WatchRegistry` (``app.state.watch``) keeps one
:class:`~server.watch.host.LiveHost` per show (its 3D view, started on the first watcher), and
:mod:`server.watch.routes` serves ``/sessions/{id}/view`` by proxying the view's loopback viser
server, behind the server's login or a signed watch link.
"""
