// Java side of the shared LCM test vector (see lcm_vectors.hpp for the rule).
// Fields are walked by reflection in declaration order, so nothing here lists
// a type's fields by hand.
import java.io.ByteArrayOutputStream;
import java.io.DataOutputStream;
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;

public class LcmVectors {
    private long k = 0;

    private Object next(Class<?> type) {
        ++k;
        if (type == double.class) return (double) k + 0.25;
        if (type == boolean.class) return (k % 2) == 1;
        if (type == long.class) return k % 100;
        if (type == byte.class) return (byte) (k % 100);
        if (type == String.class) return "s" + k;
        throw new IllegalArgumentException("unexpected field type " + type);
    }

    private void fillArray(Object array) {
        Class<?> component = array.getClass().getComponentType();
        for (int i = 0; i < Array.getLength(array); ++i) {
            if (component.isArray()) fillArray(Array.get(array, i));
            else Array.set(array, i, next(component));
        }
    }

    private void fill(Object msg) throws Exception {
        for (Field f : msg.getClass().getDeclaredFields()) {
            if (Modifier.isStatic(f.getModifiers())) continue;
            if (f.getType().isArray()) fillArray(f.get(msg));
            else f.set(msg, next(f.getType()));
        }
    }

    public static void main(String[] args) throws Exception {
        String[] names = {"joint_targets_t", "robot_state_t", "cpg_state_t", "gait_command_t", "gait_command_v2_t",
                          "leg_command_t", "loop_stats_t", "terrain_under_feet_t"};
        for (String name : names) {
            lcm.lcm.LCMEncodable msg =
                (lcm.lcm.LCMEncodable) Class.forName("hexapod." + name).getDeclaredConstructor().newInstance();
            new LcmVectors().fill(msg);
            ByteArrayOutputStream bytes = new ByteArrayOutputStream();
            msg.encode(new DataOutputStream(bytes));
            StringBuilder hex = new StringBuilder();
            for (byte b : bytes.toByteArray()) hex.append(String.format("%02x", b));
            System.out.println(name + " " + hex);
        }
    }
}
