"""docker-compose.yml and the Dockerfile cannot be run here (no Docker engine); this holds them to the
commands and settings they name: every service has a health check, Redis persists and never evicts,
the worker service scales, every ``sledyne`` command parses with our own CLI, every variable is a
setting, ports agree, and the image copies what the package needs."""

from __future__ import annotations

import importlib.util
import json
import re
import shlex
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())  # merge keys (<<) resolved
SERVICES = COMPOSE["services"]


def sledyne_commands():
    return {
        name: s["command"]
        for name, s in SERVICES.items()
        if isinstance(s.get("command"), list) and s["command"][0] == "sledyne"
    }


def parse(argv: list[str]):
    from cli.main import build_parser

    return build_parser(argv[0]).parse_args(argv)


def test_every_service_is_there_with_a_health_check():
    assert set(SERVICES) == {"redis", "postgres", "api", "worker", "viewer"}
    for name, service in SERVICES.items():
        assert service.get("healthcheck", {}).get("test"), name


def test_redis_persists_and_never_evicts():
    command = SERVICES["redis"]["command"]
    assert command[0] == "redis-server"
    assert command[command.index("--appendonly") + 1] == "yes"
    assert command[command.index("--maxmemory-policy") + 1] == "noeviction"
    assert SERVICES["redis"]["volumes"]


def test_the_worker_service_scales():
    worker = SERVICES["worker"]
    assert "container_name" not in worker
    assert "ports" not in worker
    assert worker["command"][:2] == ["sledyne", "worker"]


def test_sledyne_commands_parse_with_our_cli():
    commands = sledyne_commands()
    assert set(commands) == {"api", "worker", "viewer"}
    for name, command in commands.items():
        if command[1] == "view" and importlib.util.find_spec("cli.view") is None:
            continue  # the viewer's command ships with web/
        args = parse(command[1:])
        assert args.command == command[1], name
    api = parse(commands["api"][1:])
    assert api.host == "0.0.0.0"
    assert api.no_viewer  # the viewer is its own service


def test_ports_and_urls_agree():
    api = parse(sledyne_commands()["api"][1:])
    assert f"127.0.0.1:{api.port}:{api.port}" in SERVICES["api"]["ports"]
    assert f"127.0.0.1:{api.port}/api/v1/health" in json.dumps(SERVICES["api"]["healthcheck"]["test"])
    viewer = sledyne_commands()["viewer"]
    assert viewer[viewer.index("--api") + 1] == f"http://api:{api.port}"
    port = viewer[viewer.index("--port") + 1]
    assert f"127.0.0.1:{port}:{port}" in SERVICES["viewer"]["ports"]


def test_published_ports_are_loopback_and_the_api_answers_to_its_callers():
    """Plain HTTP is published on the host's loopback only (a TLS proxy publishes it further); the API
    allows the Host names it is called by: loopback (its health check) and "api" (the viewer)."""
    from api.settings import ApiSettings

    for name, service in SERVICES.items():
        for published in service.get("ports", []):
            assert str(published).startswith("127.0.0.1:"), (name, published)
    env = SERVICES["api"]["environment"]
    hosts = ApiSettings.model_validate({"allowed_hosts": env["SLEDYNE_ALLOWED_HOSTS"]}).allowed_hosts
    viewer = sledyne_commands()["viewer"]
    assert viewer[viewer.index("--api") + 1].split("//")[1].split(":")[0] in hosts
    assert "127.0.0.1" in hosts


def test_environment_names_settings_and_services():
    from api.settings import ApiSettings

    fields = set(ApiSettings.model_fields)
    for name in ("api", "worker", "viewer"):
        env = SERVICES[name]["environment"]
        for key in env:
            assert key.startswith("SLEDYNE_"), key
            assert key.removeprefix("SLEDYNE_").lower() in fields, key
        assert env["SLEDYNE_BROKER_URL"].startswith("redis://redis:")
        db = env["SLEDYNE_DATABASE_URL"]
        user, password, database = re.match(r"postgresql://(\w+):(\w+)@postgres:5432/(\w+)$", db).groups()
        pg = SERVICES["postgres"]["environment"]
        assert (pg["POSTGRES_USER"], pg["POSTGRES_PASSWORD"], pg["POSTGRES_DB"]) == (user, password, database)
        assert any(v.endswith(":/data") for v in SERVICES[name]["volumes"])
        assert env["SLEDYNE_DATA_DIR"] == "/data"
        assert set(SERVICES[name]["depends_on"]) >= ({"api"} if name == "viewer" else {"redis", "postgres"})


def test_the_worker_health_check_names_our_celery_app():
    test = " ".join(SERVICES["worker"]["healthcheck"]["test"])
    app = re.search(r"celery -A (\S+)", test).group(1)
    module = importlib.import_module(app)
    assert module.app.main == "sledyne"
    assert "sledyne@" in test  # the node name `sledyne worker` gives


def test_the_dockerfile_copies_the_packages_and_runs_our_cli():
    dockerfile = (ROOT / "Dockerfile").read_text()
    copied = {line.split()[1] for line in dockerfile.splitlines() if line.startswith("COPY ")}
    import tomllib

    packages = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["include"]
    assert {p.rstrip("*") for p in packages} <= copied
    assert {"pyproject.toml"} <= copied
    cmd = json.loads(re.search(r"^CMD (\[.*\])$", dockerfile, re.MULTILINE).group(1))
    assert cmd[0] == "sledyne"
    assert parse(cmd[1:]).command == "serve"
    ignored = (ROOT / ".dockerignore").read_text().split()
    assert {".git", ".venv"} <= set(ignored)


@pytest.mark.parametrize("service", ["api", "viewer"])
def test_health_checks_are_runnable_python(service):
    test = SERVICES[service]["healthcheck"]["test"]
    assert test[:3] == ["CMD", "python", "-c"]
    compile(test[3], f"{service} health check", "exec")
    shlex.split(shlex.join(test[1:]))
