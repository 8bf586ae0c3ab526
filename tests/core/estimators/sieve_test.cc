// placeholder: tests in progress
