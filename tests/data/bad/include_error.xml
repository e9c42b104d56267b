<scene version="3.0.0">
    <include filename="fragments/bad_fragment.xml"/>
</scene>
