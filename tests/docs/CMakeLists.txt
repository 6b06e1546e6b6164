# The flags of agad and aga, the job types of `aga types` and the key tables (keys and ranges) of
# docs/api.md's simulate sections against docs/api.md, docs/service.md, README.md and the schema
# generated from the readers: a flag, type or key added without documentation, or documented
# without existing, fails.
if(TARGET agad)
  add_test(NAME docs_agree
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_docs_agree.py
            --agad $<TARGET_FILE:agad> --aga $<TARGET_FILE:aga> --source ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs_agree PROPERTIES TIMEOUT 120 LABELS docs)
endif()
