// Prints the states DAIDALUS's own StateReader reads from .daa files, one line a state:
// file, aircraft, time (s), then lat lon (rad) alt (m) or x y z (m), then vx vy vz (m/s,
// east north up); "error" and the reader's message for a file it refuses. Run as
//   java -cp DAIDALUSv2.0.4.jar DaaStates.java FILE...
// (test_daa_formats.py compares what encounters.daa reads with it).
import gov.nasa.larcfm.IO.StateReader;
import gov.nasa.larcfm.Util.AircraftState;
import gov.nasa.larcfm.Util.Position;
import gov.nasa.larcfm.Util.Velocity;

public class DaaStates {
    public static void main(String[] args) {
        for (String file : args) {
            StateReader reader = new StateReader();
            reader.open(file);
            if (reader.hasError()) {
                System.out.println(file + "\terror\t" + reader.getMessage().replace('\n', ' '));
                continue;
            }
            for (int ac = 0; ac < reader.size(); ac++) {
                AircraftState state = reader.getAircraftState(ac);
                for (int i = 0; i < state.size(); i++) {
                    Position p = state.position(i);
                    Velocity v = state.velocity(i);
                    String where = p.isLatLon()
                        ? p.lat() + "\t" + p.lon() + "\t" + p.alt()
                        : p.x() + "\t" + p.y() + "\t" + p.z();
                    System.out.println(file + "\t" + state.name() + "\t" + state.time(i) + "\t"
                        + (p.isLatLon() ? "latlon" : "xyz") + "\t" + where + "\t" + v.x() + "\t"
                        + v.y() + "\t" + v.z());
                }
            }
        }
    }
}
