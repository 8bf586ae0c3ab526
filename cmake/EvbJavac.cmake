# cmake -P helper of evb_lcm_java_types: javac on every .java file lcm-gen wrote under SRC.
file(GLOB_RECURSE java_files ${SRC}/*.java)
if(NOT java_files)
  message(FATAL_ERROR "EvbJavac: lcm-gen wrote no .java file under ${SRC}")
endif()
execute_process(COMMAND ${JAVAC} -nowarn -cp ${LCM_JAR} -d ${OUT} ${java_files} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "EvbJavac: javac failed (${rc})")
endif()
