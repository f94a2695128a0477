# The installed configuration: config/otolith.yaml with exactly one line changed, http.sessions_dir,
# from /tmp (right for the source tree's demo and a developer without root) to the service's state
# directory (StateDirectory=otolith in config/otolith.service.in). Build time, from packaging.cmake:
#   cmake -DINPUT=config/otolith.yaml -DOUTPUT=build/packaging/otolith.yaml -P packaged_config.cmake
set(sessions_dir /var/lib/otolith/sessions)
file(READ "${INPUT}" text)
# The line as it is in the source: two spaces, the key, the value, its comment.
set(line_regex "\n  sessions_dir: [^ \n#]+")
string(REGEX MATCHALL "${line_regex}" found "${text}")
list(LENGTH found count)
if(NOT count EQUAL 1)
  message(FATAL_ERROR "${INPUT}: expected one 'http.sessions_dir' line indented by two spaces, found ${count}")
endif()
string(REGEX REPLACE "${line_regex}" "\n  sessions_dir: ${sessions_dir}" text "${text}")
file(WRITE "${OUTPUT}.tmp" "${text}")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
