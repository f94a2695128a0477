// What wire_participant.cpp and ros2_wire.cpp share on Fast DDS 2.x: the publisher and subscriber
// of one participant, its topics (one per name, the type registered once), readers with their
// listeners, writers, matched counts, and the publication id of a sample. Included by those two
// files only: nothing else in the server sees Fast DDS.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "server/dds/wire_participant.hpp"

namespace otolith_wire {

/// FNV-1a over the 16-byte GUID of the writer a sample came from: one id for a publisher in every
/// log, whichever of its topics it came on.
inline PublicationId publication_id(const eprosima::fastdds::dds::InstanceHandle_t& h) {
  std::uint64_t hash = 1469598103934665603ull;
  for (std::size_t i = 0; i < 16; ++i) {
    hash ^= h.value[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

/// A participant's publisher and subscriber and what they made; throws std::runtime_error, naming
/// the topic, when Fast DDS refuses an entity. The owner deletes the entities.
struct FastDdsEntities {
  eprosima::fastdds::dds::DomainParticipant* participant = nullptr;
  eprosima::fastdds::dds::Publisher* publisher = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber = nullptr;
  std::vector<eprosima::fastdds::dds::Topic*> topics;
  std::vector<
      std::pair<eprosima::fastdds::dds::DataReader*, std::unique_ptr<eprosima::fastdds::dds::DataReaderListener>>>
      readers;

  /// The topic of that name, made (and its type registered) the first time.
  template <typename PubSubType>
  eprosima::fastdds::dds::Topic* topic(const std::string& name) {
    namespace dds = eprosima::fastdds::dds;
    for (auto* t : topics)
      if (t->get_name() == name) return t;
    dds::TypeSupport type(new PubSubType());
    if (participant->find_type(type.get_type_name()) == nullptr) type.register_type(participant);
    dds::Topic* t = participant->create_topic(name, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    if (t == nullptr) throw std::runtime_error("DDS: cannot create topic " + name);
    topics.push_back(t);
    return t;
  }

  template <typename PubSubType>
  eprosima::fastdds::dds::DataWriter* writer(const std::string& topic_name,
                                             const eprosima::fastdds::dds::DataWriterQos& qos) {
    eprosima::fastdds::dds::Topic* t = topic<PubSubType>(topic_name);
    eprosima::fastdds::dds::DataWriter* w = publisher->create_datawriter(t, qos);
    if (w == nullptr) throw std::runtime_error("DDS: cannot create writer on " + topic_name);
    return w;
  }

  /// A reader calling `listener`, which lives as long as the reader.
  template <typename PubSubType>
  eprosima::fastdds::dds::DataReader* reader(const std::string& topic_name,
                                             const eprosima::fastdds::dds::DataReaderQos& qos,
                                             std::unique_ptr<eprosima::fastdds::dds::DataReaderListener> listener) {
    eprosima::fastdds::dds::Topic* t = topic<PubSubType>(topic_name);
    eprosima::fastdds::dds::DataReader* r = subscriber->create_datareader(t, qos, listener.get());
    if (r == nullptr) throw std::runtime_error("DDS: cannot create reader on " + topic_name);
    readers.emplace_back(r, std::move(listener));
    return r;
  }
};

/// Matched readers of a writer (0 before it exists).
inline int matched_subscribers(eprosima::fastdds::dds::DataWriter* w) {
  if (w == nullptr) return 0;
  eprosima::fastdds::dds::PublicationMatchedStatus st;
  w->get_publication_matched_status(st);
  return st.current_count;
}

/// Matched writers of a reader (0 before it exists).
inline int matched_publishers(eprosima::fastdds::dds::DataReader* r) {
  if (r == nullptr) return 0;
  eprosima::fastdds::dds::SubscriptionMatchedStatus st;
  r->get_subscription_matched_status(st);
  return st.current_count;
}

}  // namespace otolith_wire
