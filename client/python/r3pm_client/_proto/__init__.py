"""The gRPC stubs of proto/r3pm/v1/registration.proto, generated when the package
is built (client/python/stage_package.py) and never committed. Their import of
`r3pm.v1.registration_pb2` is rewritten to this package, so that the installed
client does not need a top-level `r3pm` package on sys.path."""
