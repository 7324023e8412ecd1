// armcap-hub's PostgreSQL schema, one migration per version (daemon/hub/hub.md "Schema").
#include "hub_schema.h"

namespace armcap::daemon {

// Migration i takes the schema from version i to i + 1. Append only: never edit a shipped one.
const char* const kHubMigrations[] = {
    // 0 -> 1: kiosks and their cursors, sessions keyed by the kiosk's uid with the kiosk's own
    // rows beside them (samples, angles, joint summary, movement metrics), the pull record.
    R"sql(
CREATE TABLE kiosks(
  name text PRIMARY KEY,
  patient text NOT NULL,
  url text NOT NULL,
  cursor bigint NOT NULL DEFAULT 0,
  failures integer NOT NULL DEFAULT 0,
  next_attempt_at timestamptz,
  last_success_at timestamptz,
  last_error text NOT NULL DEFAULT '');
CREATE TABLE sessions(
  uid uuid PRIMARY KEY,
  kiosk text NOT NULL REFERENCES kiosks(name) ON UPDATE CASCADE,
  kiosk_session_id bigint NOT NULL,
  change_number bigint NOT NULL,
  state text NOT NULL,
  started_at timestamptz NOT NULL,
  duration_s double precision,
  sample_count bigint NOT NULL,
  end_reason text NOT NULL,
  cut_short boolean NOT NULL,
  camera text NOT NULL,
  error text NOT NULL,
  mounting jsonb,
  subject jsonb,
  report jsonb,
  pulled_at timestamptz NOT NULL DEFAULT now());
CREATE INDEX sessions_by_kiosk_start ON sessions(kiosk, started_at);
CREATE TABLE samples(
  session_uid uuid NOT NULL REFERENCES sessions(uid) ON DELETE CASCADE,
  frame bigint NOT NULL,
  device_time_s double precision NOT NULL,
  host_time_s double precision NOT NULL,
  shoulder_u_px double precision, shoulder_v_px double precision, shoulder_x_m double precision,
  shoulder_y_m double precision, shoulder_z_m double precision, shoulder_state smallint NOT NULL,
  elbow_u_px double precision, elbow_v_px double precision, elbow_x_m double precision,
  elbow_y_m double precision, elbow_z_m double precision, elbow_state smallint NOT NULL,
  hand_u_px double precision, hand_v_px double precision, hand_x_m double precision,
  hand_y_m double precision, hand_z_m double precision, hand_state smallint NOT NULL,
  truth_shoulder_flexion_deg double precision, truth_shoulder_abduction_deg double precision,
  truth_shoulder_rotation_deg double precision, truth_elbow_flexion_deg double precision,
  PRIMARY KEY(session_uid, frame));
CREATE TABLE angles(
  session_uid uuid NOT NULL REFERENCES sessions(uid) ON DELETE CASCADE,
  sample integer NOT NULL,
  time_s double precision NOT NULL,
  shoulder_flexion_deg double precision, shoulder_abduction_deg double precision,
  shoulder_rotation_deg double precision, elbow_flexion_deg double precision,
  PRIMARY KEY(session_uid, sample));
CREATE TABLE joint_summary(
  session_uid uuid NOT NULL REFERENCES sessions(uid) ON DELETE CASCADE,
  joint text NOT NULL,
  min_deg double precision, max_deg double precision, range_deg double precision,
  peak_velocity_deg_s double precision,
  PRIMARY KEY(session_uid, joint));
CREATE TABLE session_metrics(
  session_uid uuid PRIMARY KEY REFERENCES sessions(uid) ON DELETE CASCADE,
  status text NOT NULL,
  reliable_fraction double precision NOT NULL,
  movements integer NOT NULL,
  measured_movements integer NOT NULL);
CREATE TABLE session_measures(
  session_uid uuid NOT NULL REFERENCES sessions(uid) ON DELETE CASCADE,
  measure text NOT NULL,
  median double precision,
  smallest_real_difference double precision,
  movements integer NOT NULL,
  PRIMARY KEY(session_uid, measure));
CREATE TABLE movements(
  session_uid uuid NOT NULL REFERENCES sessions(uid) ON DELETE CASCADE,
  movement integer NOT NULL,
  start_s double precision NOT NULL,
  end_s double precision NOT NULL,
  status text NOT NULL,
  PRIMARY KEY(session_uid, movement));
CREATE TABLE movement_measures(
  session_uid uuid NOT NULL REFERENCES sessions(uid) ON DELETE CASCADE,
  movement integer NOT NULL,
  measure text NOT NULL,
  value double precision,
  PRIMARY KEY(session_uid, movement, measure));
CREATE TABLE pulls(
  id bigserial PRIMARY KEY,
  kiosk text NOT NULL REFERENCES kiosks(name) ON UPDATE CASCADE,
  trigger text NOT NULL,
  backend_pid integer NOT NULL DEFAULT pg_backend_pid(),
  started_at timestamptz NOT NULL DEFAULT now(),
  finished_at timestamptz,
  outcome text NOT NULL DEFAULT 'running',
  cursor_before bigint NOT NULL,
  cursor_after bigint NOT NULL,
  sessions_stored integer NOT NULL DEFAULT 0,
  error text NOT NULL DEFAULT '');
CREATE INDEX pulls_by_kiosk ON pulls(kiosk, id);
)sql",
    // 1 -> 2: the identity of the kiosk database a cursor counts in (its change feed's
    // database_id): a kiosk reinstalled with a new database numbers its changes from 1 again,
    // and a cursor from the old one would skip them. '' = not known yet.
    R"sql(
ALTER TABLE kiosks ADD COLUMN database_id text NOT NULL DEFAULT '';
)sql",
    // 2 -> 3: the clinic dashboard's users (crypt(3) yescrypt hashes) and their logins (the
    // SHA-256 of each login cookie's token, never the token); each kiosk's last status
    // answer (its state, fault and camera check) as of the pull that read it.
    R"sql(
CREATE TABLE clinic_users(
  name text PRIMARY KEY,
  password_hash text NOT NULL,
  created_at timestamptz NOT NULL DEFAULT now());
CREATE TABLE clinic_logins(
  token_sha256 text PRIMARY KEY,
  user_name text NOT NULL REFERENCES clinic_users(name) ON DELETE CASCADE,
  created_at timestamptz NOT NULL DEFAULT now(),
  expires_at timestamptz NOT NULL);
ALTER TABLE kiosks ADD COLUMN status jsonb, ADD COLUMN status_at timestamptz;
CREATE FUNCTION iso_utc(t timestamptz) RETURNS text LANGUAGE sql IMMUTABLE
  RETURN to_char(t AT TIME ZONE 'UTC', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"');
)sql",
};
const int kHubSchemaVersion = sizeof kHubMigrations / sizeof kHubMigrations[0];

}  // namespace armcap::daemon
