"""The autopilot: flight modes, mission executor, failsafes, parameter table.

API for the MAVLink layer (everything acts at the flight computer's current
time; nothing here blocks or does I/O); import each name from its module, so
importing the light `status` types never pulls in the commander::

    fc = FlightComputer(params=ParamStore(), estimator=...)   # flight_computer.py
    ap = fc.autopilot                                         # commander.Autopilot

    # commands -> CommandResult(result: MavResult, reason: str); .accepted
    ap.arm(force=False)            ap.disarm(force=False)      # 400
    ap.takeoff(alt_rel_m=None)     # 22 (None/NaN: MIS_TAKEOFF_ALT above home)
    ap.land()  ap.rtl()  ap.hold() # 21, 20 / DO_SET_MODE 4.6, 4.5, 4.3
    ap.set_mode(FlightMode.from_px4(main, sub))               # 176 (None -> unsupported)
    ap.start_mission(first_seq=None)                          # 300: arms, flies
    ap.set_current(seq)            # MISSION_SET_CURRENT / 224; mode unchanged
    ap.goto(lat_deg, lon_deg, alt_amsl_m)                     # 192 DO_REPOSITION
    ap.set_cruise_speed(speed_mps)                            # 178 DO_CHANGE_SPEED

    # mission storage (validated; a refusal keeps the old mission)
    result, reason = ap.set_mission(items)   # items: MissionItem (mission.py)
    ap.clear_mission();  ap.mission.items    # the stored tuple, for download
    check_item(item) / check_mission(items)  # -> ItemProblem(seq, result, reason) | None
    ap.set_fence(items); ap.set_rally(items) # MISSION_TYPE_FENCE / RALLY (geofence.py), same rules
    ap.fence_items; ap.rally_items           # the stored tuples

    # ground link (feeds the link-loss failsafe COM_DL_LOSS_T / NAV_DLL_ACT)
    ap.on_gcs_heartbeat()   or   ap.set_gcs_silence(silence_s | None)

    # state
    ap.status() -> AutopilotStatus   # mode, armed, landed_state, mission seq/total/
                                     # state, home, battery, failsafes, arm_ready
    ap.events_since(n) -> tuple[Event, ...]; ap.event_count   # STATUSTEXT,
                                     # ITEM_REACHED (seq) -> MISSION_ITEM_REACHED
    fc.params: ParamStore            # PARAM service: spec(), index(), set(), [name]

Modes (PX4 AUTO sub-modes): HOLD 4.3 holds position (on the ground: stays
landed); TAKEOFF 4.2 climbs to MIS_TAKEOFF_ALT at MPC_TKO_SPEED, then HOLD;
MISSION 4.4 flies the items (from the ground it first climbs to
max(MIS_TAKEOFF_ALT, first item's altitude), land detection off until then; at
the end it holds with the mission COMPLETE, or returns if MIS_RTL_AFTER); RTL
4.5 climbs to RTL_RETURN_ALT, returns, lands; LAND 4.6 lands here. Arming is
refused with the reason (no GPS fix, estimator invalid, battery low, no
mission in MISSION mode); COM_DISARM_LAND after touchdown disarms.

Failsafes (each a parameter): GPS silent COM_POS_FS_DELAY s -> HOLD on flow +
baro, LAND after COM_GPS_LOSS_T; estimator unhealthy COM_EST_FS_T s -> LAND;
GCS link silent COM_DL_LOSS_T s -> NAV_DLL_ACT (1 hold, 2 RTL, 3 land);
battery at BAT_CRIT_THR -> COM_LOW_BAT_ACT (2 land, 3 RTL), BAT_EMERGEN_THR -> LAND.
Geofence (on the estimate, every tick): outside the inclusion zones, inside an
exclusion zone, beyond GF_MAX_HOR_DIST or GF_MAX_VER_DIST -> GF_ACTION (1 warn,
2 hold, 3 RTL, 5 land); arming is refused outside it. RTL lands at the nearest
rally point when one is closer than home.
"""
