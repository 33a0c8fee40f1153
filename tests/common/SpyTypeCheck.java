// lcm-spy's own type lookup (lcm.spy.LCMTypeDatabase, which scans the
// classpath the way `tools/hexapod spy` sets it) applied to every event of a
// log: each project channel must decode to a class, never "??".
import java.io.DataInputStream;
import java.io.ByteArrayInputStream;
import java.util.TreeMap;

public class SpyTypeCheck {
    public static void main(String[] args) throws Exception {
        lcm.spy.LCMTypeDatabase types = new lcm.spy.LCMTypeDatabase();
        lcm.logging.Log log = new lcm.logging.Log(args[0], "r");
        TreeMap<String, String> seen = new TreeMap<>();
        int unknown = 0;
        while (true) {
            lcm.logging.Log.Event event;
            try {
                event = log.readNext();
            } catch (java.io.EOFException end) {
                break;
            }
            if (!event.channel.startsWith("HEXAPOD_") || event.channel.equals("HEXAPOD_RUN_MARK")) continue;
            long fingerprint = new DataInputStream(new ByteArrayInputStream(event.data)).readLong();
            Class<?> cls = types.getClassByFingerprint(fingerprint);
            if (cls == null) {
                ++unknown;
                seen.put(event.channel, "??");
                continue;
            }
            // Decode it as lcm-spy would, through the class's DataInput constructor.
            cls.getConstructor(java.io.DataInput.class).newInstance(new DataInputStream(new ByteArrayInputStream(event.data)));
            seen.put(event.channel, cls.getName());
        }
        for (java.util.Map.Entry<String, String> e : seen.entrySet()) System.out.println(e.getKey() + " " + e.getValue());
        System.exit(unknown == 0 && !seen.isEmpty() ? 0 : 1);
    }
}
