from tests.integration.conftest import guarded_server, movenet_server, server_url  # noqa: F401 - the same real servers
