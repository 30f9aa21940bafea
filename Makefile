# Test targets. Keep runs small on shared machines: no target starts more than 2 worker processes.
PYTHON ?= .venv/bin/python
SOAK_FUZZ_EXAMPLES ?= 500

.PHONY: test reliability soak

# The README's test command: every test; slow ones skip themselves unless RUN_SLOW=1.
test:
	$(PYTHON) -m pytest -q

# Only the reliability tests (determinism, hostile input, CLIs, crash-safe sweeps, model files), about 70 s.
reliability:
	$(PYTHON) -m pytest -q tests/test_reliability_determinism.py tests/test_reliability_fuzz.py \
		tests/test_reliability_cli.py tests/test_reliability_sweeps.py tests/test_reliability_models.py

# The slow checks (see docs/reliability.md): the 10,000 s N = 20 soak trial, run twice (about 4 minutes on a
# shared 2-core machine), and the fuzz tests with SOAK_FUZZ_EXAMPLES examples per property instead of 50.
soak:
	RUN_SLOW=1 CHAINENV_FUZZ_EXAMPLES=$(SOAK_FUZZ_EXAMPLES) $(PYTHON) -m pytest -q -s \
		tests/test_reliability_soak.py tests/test_reliability_fuzz.py
