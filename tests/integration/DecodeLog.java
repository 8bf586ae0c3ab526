// Reads an LCM log with LCM's own Java reader and decodes every event on one channel with the
// generated Java type evblcm.reward_request (the jar that lcm-spy uses to show the traffic).
// Prints "decoded N requests, R rows, ids a,b,..." and exits 1 if any event fails to decode.
// Used by tests/integration/lcm_log_replay_test.py.
import java.io.IOException;
import java.util.ArrayList;
import java.util.List;

import lcm.logging.Log;

public class DecodeLog {
  public static void main(String[] args) throws IOException {
    if (args.length != 2) {
      System.err.println("usage: DecodeLog LOG CHANNEL");
      System.exit(2);
    }
    Log log = new Log(args[0], "r");
    int count = 0;
    long rows = 0;
    List<Long> ids = new ArrayList<>();
    while (true) {
      Log.Event e;
      try {
        e = log.readNext();
      } catch (java.io.EOFException end) {
        break;
      }
      if (!e.channel.equals(args[1])) continue;
      try {
        evblcm.reward_request r = new evblcm.reward_request(e.data);
        if (r.obs.length != (long) r.rows * r.obs_dim) throw new IOException("obs length " + r.obs.length);
        ++count;
        rows += r.rows;
        ids.add(r.request_id);
      } catch (IOException bad) {
        System.err.println("DecodeLog: event " + e.eventNumber + " on " + e.channel + ": " + bad.getMessage());
        System.exit(1);
      }
    }
    StringBuilder s = new StringBuilder();
    for (int i = 0; i < ids.size(); ++i) s.append(i == 0 ? "" : ",").append(ids.get(i));
    System.out.println("decoded " + count + " requests, " + rows + " rows, ids " + s);
  }
}
