"""R10: schemathesis (valid and invalid requests generated from the OpenAPI schema) against a
real `ascent serve`: no 5xx on any operation. Bounded: MAX_EXAMPLES per operation and mode, one
server, campaigns capped at 3 cases (ASCENT_MAX_CASES) so that valid submits stay cheap.

Hypothesis is driven directly from each operation's strategy: schemathesis' pytest
integration (`from_fixture`) does not run on pytest 9.
"""

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from servers import AscentServer

MAX_EXAMPLES = 10


def test_no_server_error_on_generated_requests(tmp_path):
    # with a worker: the valid submits queue runs, and /healthz is 503 while no worker lives
    with AscentServer(tmp_path, with_worker=True, ASCENT_MAX_CASES="3") as srv:
        schema = schemathesis.openapi.from_url(srv.url + "/api/v1/openapi.json")
        operations = [r.ok() for r in schema.get_all_operations()]
        assert len(operations) >= 10, [op.label for op in operations]
        calls: dict[str, int] = {}
        for op in operations:
            for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):
                _fuzz(op, mode, calls)
        assert all(calls.get(op.label, 0) >= 2 for op in operations), calls


def _fuzz(op: schemathesis.APIOperation, mode: GenerationMode, calls: dict[str, int]) -> None:
    @given(case=op.as_strategy(generation_mode=mode))
    @settings(
        max_examples=MAX_EXAMPLES,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    def run(case: schemathesis.Case) -> None:
        case.call_and_validate(checks=[not_a_server_error], timeout=60)
        calls[op.label] = calls.get(op.label, 0) + 1

    run()
