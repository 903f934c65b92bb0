"""The MRGNC task server's TCP protocol (`pcrgn serve`): framing, commands, a restricted unpickler,
the server, a client, and the parity and fuzz runs. `docs/mrgnc_socket.md` describes it."""
