"""The MRGNC task server's TCP protocol (`pcrgn serve`): framing, commands, a restricted unpickler,
the server, a client, and a loopback harness serving clients in the same process.
`docs/mrgnc_socket.md` describes it."""
