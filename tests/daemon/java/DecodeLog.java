// Decodes an lcm-logger log the way lcm-spy does, without its GUI: every event's type is looked
// up by fingerprint in lcm.spy.LCMTypeDatabase (which scans the classpath, so the aldmp types
// jar must be on it) and decoded with that class.
//   java -cp lcm.jar:aldmp_lcmtypes.jar:aldmp_decode_log.jar DecodeLog LOG
// Prints "channel <name> <class> <count>" per channel, "setpoint <tick> <position...>" per
// setpoint (shortest round-trip doubles) and "undecodable <n>"; exits 1 if any event failed.
//   java -cp ... DecodeLog --fingerprints CLASS...
// Prints "<class> 0x<LCM_FINGERPRINT, 16 hex digits> found|missing" per class: whether the
// type database finds that class by its fingerprint; exits 1 if one is missing.
import java.io.ByteArrayInputStream;
import java.io.DataInputStream;
import java.io.EOFException;
import java.util.TreeMap;

import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public class DecodeLog {
  public static void main(String[] args) throws Exception {
    LCMTypeDatabase types = new LCMTypeDatabase();
    if (args.length > 0 && args[0].equals("--fingerprints")) {
      System.exit(printFingerprints(types, args));
    }
    Log log = new Log(args[0], "r");
    TreeMap<String, String> classes = new TreeMap<>();
    TreeMap<String, Integer> counts = new TreeMap<>();
    StringBuilder setpoints = new StringBuilder();
    int undecodable = 0;
    while (true) {
      Log.Event event;
      try {
        event = log.readNext();
      } catch (EOFException end) {
        break;
      }
      long fingerprint = new DataInputStream(new ByteArrayInputStream(event.data)).readLong();
      Class<?> type = types.getClassByFingerprint(fingerprint);
      if (type == null) {
        ++undecodable;
        continue;
      }
      Object message = type.getConstructor(byte[].class).newInstance((Object) event.data);
      classes.put(event.channel, type.getName());
      counts.merge(event.channel, 1, Integer::sum);
      if (message instanceof aldmp.lcmt_setpoint) {
        aldmp.lcmt_setpoint setpoint = (aldmp.lcmt_setpoint) message;
        setpoints.append("setpoint ").append(setpoint.tick);
        for (double p : setpoint.position) setpoints.append(' ').append(Double.toString(p));
        setpoints.append('\n');
      }
    }
    for (String channel : counts.keySet()) {
      System.out.println("channel " + channel + " " + classes.get(channel) + " " + counts.get(channel));
    }
    System.out.print(setpoints);
    System.out.println("undecodable " + undecodable);
    System.exit(undecodable == 0 ? 0 : 1);
  }

  private static int printFingerprints(LCMTypeDatabase types, String[] args) throws Exception {
    int missing = 0;
    for (int i = 1; i < args.length; ++i) {
      long fingerprint = Class.forName(args[i]).getField("LCM_FINGERPRINT").getLong(null);
      Class<?> found = types.getClassByFingerprint(fingerprint);
      boolean same = found != null && found.getName().equals(args[i]);
      if (!same) ++missing;
      System.out.println(args[i] + " " + String.format("0x%016x", fingerprint)
          + (same ? " found" : " missing"));
    }
    return missing == 0 ? 0 : 1;
  }
}
