"""The task layer: the dm_control task and `make_env`, one episode (`run_episode`), the curriculum
training and policy files, the test protocol and its test sets. Imports `sim` and `learning`."""
