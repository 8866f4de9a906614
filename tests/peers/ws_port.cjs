// Preloaded into the Foxglove example servers (`node -r tests/peers/ws_port.cjs ...`) so that a
// test can run `mcap-play` on a free port: its port is fixed at 8765 in the example's code.
// SITESCAN_WS_PORT (0 = any free port) replaces the port; the port bound is printed to stderr as
// `SITESCAN_WS_PORT=<port>`.
const path = require("path");
const examples = path.dirname(require.resolve("@foxglove/ws-protocol-examples/package.json"));
const ws = require(require.resolve("ws", { paths: [examples] }));
const Original = ws.WebSocketServer;
class PortServer extends Original {
  constructor(options, callback) {
    const port = process.env.SITESCAN_WS_PORT;
    if (port !== undefined && options && options.port !== undefined) {
      options = { ...options, port: Number(port), host: "127.0.0.1" };
    }
    super(options, callback);
    this.on("listening", () => {
      process.stderr.write(`SITESCAN_WS_PORT=${this.address().port}\n`);
    });
  }
}
ws.WebSocketServer = PortServer;
ws.Server = PortServer;
