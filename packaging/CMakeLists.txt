# packaging/: what `cmake --install` puts on a machine, in the GNUInstallDirs layout. Configure
# with -DCMAKE_INSTALL_PREFIX=/usr for Debian's paths (/usr/bin, /etc/inclino, /usr/share/doc);
# docs/install.md lists the tree and explains the service's hardening.
include(GNUInstallDirs)

# systemd's unit folders are lib/systemd/system and lib/sysusers.d under the prefix on every
# architecture (never the multiarch CMAKE_INSTALL_LIBDIR); systemd searches /usr/lib and
# /usr/local/lib alike.
set(INCLINO_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING
    "Where the systemd unit goes, relative to the prefix or absolute")
set(INCLINO_SYSUSERS_DIR "lib/sysusers.d" CACHE STRING
    "Where the sysusers.d file that creates the service's user goes")

# The paths the unit and the config name, as installed (DESTDIR excluded).
set(INCLINO_CONFIG_DIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/inclino")
set(INCLINO_DEVICE_BIN "${CMAKE_INSTALL_FULL_BINDIR}/inclino-device")
set(INCLINO_DOC_DIR "${CMAKE_INSTALL_FULL_DOCDIR}")
# StateDirectory=inclino: systemd creates /var/lib/inclino for the service's user, whatever the
# prefix, so the store lives there.
set(INCLINO_STATE_DIR "/var/lib/inclino")
configure_file(inclino-device.service.in ${CMAKE_CURRENT_BINARY_DIR}/inclino-device.service @ONLY)
configure_file(device.conf.in ${CMAKE_CURRENT_BINARY_DIR}/device.conf @ONLY)

# The EDS of node 1, written by the gateway from the object dictionary at build time (the DBC
# files are committed: scripts/regenerate rewrites them and the ProtoGenerated tests check them).
set(INCLINO_EDS ${CMAKE_CURRENT_BINARY_DIR}/inclino.eds)
add_custom_command(OUTPUT ${INCLINO_EDS}
                   COMMAND inclino-gateway eds --node 1 --out ${INCLINO_EDS}
                   DEPENDS inclino-gateway
                   COMMENT "Writing the EDS of node 1 (inclino-gateway eds --node 1)"
                   VERBATIM)
add_custom_target(inclino_eds ALL DEPENDS ${INCLINO_EDS})

install(TARGETS inclino-device inclino-gateway RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${INCLINO_ROOT}/dbc/inclino.dbc ${INCLINO_ROOT}/dbc/inclino-j1939.dbc
        DESTINATION ${CMAKE_INSTALL_DATADIR}/inclino/dbc)
install(FILES ${INCLINO_EDS} DESTINATION ${CMAKE_INSTALL_DATADIR}/inclino/eds)
install(FILES ${INCLINO_ROOT}/README.md ${INCLINO_ROOT}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${INCLINO_ROOT}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs
        FILES_MATCHING PATTERN "*.md" PATTERN "*.png")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/inclino-device.service
        DESTINATION ${INCLINO_SYSTEMD_UNIT_DIR})
install(FILES sysusers.conf DESTINATION ${INCLINO_SYSUSERS_DIR} RENAME inclino.conf)
# The config is the administrator's: mode 0644, it holds paths, never the secret itself.
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/device.conf DESTINATION ${INCLINO_CONFIG_DIR})
